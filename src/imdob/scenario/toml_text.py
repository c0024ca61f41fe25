"""TOML text of a scenario mapping: what imdob writes as a scenario file (campaign cases,
designed scenarios), numbers in full precision, read back to the same mapping."""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from typing import Any

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+$")


def scenario_toml(mapping: Mapping[str, Any], comment: str = "") -> str:
    """``mapping`` as TOML text (numbers in full precision), with ``comment`` lines on top.

    Examples
    --------
    >>> import tomllib
    >>> m = {"name": "a", "plant": {"gravity": 9.81}, "reference": [{"offset": 0.5}]}
    >>> tomllib.loads(scenario_toml(m)) == m
    True
    >>> print(scenario_toml({"observer": {"chen": {"c": 300.0}}}), end="")
    [observer.chen]
    c = 300.0
    """
    lines = [f"# {line}".rstrip() for line in comment.splitlines()]
    _table(lines, mapping, [])
    return "\n".join(lines).lstrip("\n") + "\n"


def _table(lines: list[str], table: Mapping[str, Any], path: list[str]) -> None:
    nested = {k: v for k, v in table.items() if isinstance(v, Mapping) or _table_array(v)}
    for key, value in table.items():
        if key not in nested:
            lines.append(f"{_key(key)} = {_value(value)}")
    for key, value in nested.items():
        header = ".".join(_key(k) for k in [*path, key])
        if isinstance(value, Mapping):
            if not value or any(not isinstance(v, Mapping) for v in value.values()):
                lines += ["", f"[{header}]"]  # a table of tables alone needs no header
            _table(lines, value, [*path, key])
        else:
            for item in value:
                lines += ["", f"[[{header}]]"]
                _table(lines, item, [*path, key])


def _table_array(value: Any) -> bool:
    """An array of tables that hold arrays or tables (written as ``[[key]]`` sections)."""
    return (
        isinstance(value, list)
        and bool(value)
        and all(isinstance(v, Mapping) for v in value)
        and any(isinstance(x, list | Mapping) for v in value for x in v.values())
    )


def _key(key: str) -> str:
    return key if _BARE_KEY.match(key) else json.dumps(key)


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)  # also inf and nan, which TOML spells the same way
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + " }"
    if value and all(isinstance(v, Mapping) for v in value):  # one inline table a line
        return "[\n" + "".join(f"    {_value(v)},\n" for v in value) + "]"
    return "[" + ", ".join(_value(v) for v in value) + "]"
