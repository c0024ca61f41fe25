"""The export's parameters as YAML in the layout a ros2_control controller reads.

``ros2_control`` loads a controller's parameters from ``<controller>: ros__parameters: ...``
with scalars and flat arrays only, so every matrix is written row-major and flat beside its
shape (``A: {shape: [n, nu, nu], data: [...]}``). The emitter writes that subset and
:func:`read_yaml` reads it back (maps by two-space indentation, numbers, quoted strings,
``null``/``true``/``false`` and one-line ``[...]`` lists): PyYAML is not a dependency. Every
float is written with :func:`repr`, which reads back as the same double.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from imdob.errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    from imdob.export.design import ExportedController

#: The controller's name in the YAML (its top-level key).
CONTROLLER_NAME = "imdob_controller"


def _scalar(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    return json.dumps(str(value))  # a double-quoted YAML string


def _emit(data: Mapping[str, Any], indent: int, lines: list[str]) -> None:
    pad = "  " * indent
    for key, value in data.items():
        if isinstance(value, Mapping):
            lines.append(f"{pad}{key}:")
            _emit(value, indent + 1, lines)
        elif isinstance(value, list | tuple):
            lines.append(f"{pad}{key}: [{', '.join(_scalar(v) for v in value)}]")
        else:
            lines.append(f"{pad}{key}: {_scalar(value)}")


def to_yaml(export: ExportedController) -> str:
    """The ros2_control-style YAML of ``export`` (module docstring).

    Parameters
    ----------
    export : ExportedController

    Returns
    -------
    str
    """
    parameters: dict[str, Any] = {
        "observer": export.observer,
        "joints": list(export.joint_names),
        "delay": export.delay,
        "spectral_radius": export.spectral_radius,
    }
    for key, value in export.parameters.items():
        if isinstance(value, list) and value and isinstance(value[0], list):  # a matrix
            array = np.asarray(value, dtype=float)
            value = {"shape": list(array.shape), "data": array.ravel().tolist()}
        elif key == "torque_limits" and value is None:
            value = []  # ros2 parameters have no null: an empty list is no saturation
        parameters[key] = value
    lines = [
        f"# imdob export: observer {export.observer!r}; the step is imdob_controller_step",
        *(f"# note: {note}" for note in export.notes),
    ]
    _emit({CONTROLLER_NAME: {"ros__parameters": parameters}}, 0, lines)
    return "\n".join(lines) + "\n"


def _parse_scalar(text: str, where: str) -> Any:
    text = text.strip()
    if text.startswith('"'):
        return json.loads(text)
    if text in ("null", "~"):
        return None
    if text in ("true", "false"):
        return text == "true"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        raise InputError.rule(
            where, "be a number, a quoted string, null or a boolean", text
        ) from None


def _split_list(body: str) -> list[str]:
    """The items of a one-line list body, commas inside quoted strings kept."""
    items, current, quoted = [], "", False
    for char in body:
        if char == '"' and not current.endswith("\\"):
            quoted = not quoted
        if char == "," and not quoted:
            items.append(current)
            current = ""
        else:
            current += char
    if current.strip():
        items.append(current)
    return items


def read_yaml(text: str) -> dict[str, Any]:
    """The mapping of a YAML in the subset :func:`to_yaml` writes (module docstring).

    Parameters
    ----------
    text : str

    Returns
    -------
    dict

    Raises
    ------
    InputError
        A line outside the subset (named by its number).

    Examples
    --------
    >>> read_yaml('a:\\n  b: [1, 2.5, "x"]\\n  c: null\\n')
    {'a': {'b': [1, 2.5, 'x'], 'c': None}}
    """
    root: dict[str, Any] = {}
    stack: list[tuple[int, dict[str, Any]]] = [(-1, root)]
    for number, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        where = f"YAML line {number}"
        indent = len(line) - len(line.lstrip(" "))
        key, sep, rest = line.strip().partition(":")
        if not sep or indent % 2:
            raise InputError.rule(where, "be 'key: value' indented by two spaces", line)
        while stack[-1][0] >= indent:
            stack.pop()
        parent = stack[-1][1]
        rest = rest.strip()
        if not rest:
            child: dict[str, Any] = {}
            parent[key] = child
            stack.append((indent, child))
        elif rest.startswith("["):
            if not rest.endswith("]"):
                raise InputError.rule(where, "hold a one-line list [...]", rest)
            parent[key] = [_parse_scalar(item, where) for item in _split_list(rest[1:-1])]
        else:
            parent[key] = _parse_scalar(rest, where)
    return root


def from_yaml(text: str) -> ExportedController:
    """The export from :func:`to_yaml`'s text.

    Parameters
    ----------
    text : str

    Returns
    -------
    ExportedController
    """
    from imdob.export.design import ExportedController

    data = read_yaml(text)
    try:
        parameters = dict(data[CONTROLLER_NAME]["ros__parameters"])
    except (KeyError, TypeError):
        raise InputError.rule(
            "YAML", f"have {CONTROLLER_NAME}.ros__parameters", sorted(data)
        ) from None
    header = {
        key: parameters.pop(key) for key in ("observer", "joints", "delay", "spectral_radius")
    }
    for key, block in parameters.items():
        if isinstance(block, dict) and set(block) == {"shape", "data"}:
            parameters[key] = np.reshape(block["data"], block["shape"]).tolist()
    if parameters.get("torque_limits") == []:
        parameters["torque_limits"] = None
    notes = [
        line.removeprefix("# note: ") for line in text.splitlines() if line.startswith("# note: ")
    ]
    return ExportedController(
        header["observer"],
        tuple(header["joints"]),
        parameters,
        int(header["delay"]),
        float(header["spectral_radius"]),
        tuple(notes),
    )
