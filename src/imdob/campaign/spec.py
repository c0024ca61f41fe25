"""The campaign file: a TOML file of grid and random axes over a scenario.

:data:`EXAMPLE` shows every key (``imdob campaign --help`` prints it); every one is optional
(a file with no axis is one case of its scenario).

Axis names are scenario keys (:mod:`imdob.campaign.keys`); every observer the campaign runs has
its ``[observer.<table>]`` keys (the scenario's values, or the observer's defaults), so
``observer.dob.omega_q`` is an axis of a campaign that runs ``dob``. A random axis name may be a
pattern (``*``, ``?``, ``[...]``, as :func:`fnmatch.fnmatchcase`) that stands for every number
key it matches (derived keys such as the payload only by name), each drawn on its own.
Distributions: ``uniform``, ``loguniform``, ``normal`` (truncated to ``[low, high]``) and
``integers`` (``low`` to ``high`` inclusive); every one needs ``low < high``. With
``relative = true`` the draw multiplies the scenario's value.

The cases are every grid point times ``samples`` draws times the controllers
(:mod:`imdob.campaign.cases`). Each grid value and each random bound is checked against the
scenario's rules when the file is read, so a value no case could use is an error before any
work.
"""

from __future__ import annotations

import difflib
import fnmatch
import hashlib
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from imdob._display import Display, Displayed
from imdob.campaign.keys import (
    DERIVED,
    base_value,
    build_scenario,
    cell_text,
    parameter_keys,
    resolve_key,
    scenario_mapping,
)
from imdob.errors import InputError, require_positive
from imdob.observer import OBSERVERS
from imdob.scenario.expressions import parse_expression, parse_integer, parse_toml
from imdob.scenario.model import Scenario, load_scenario

#: A campaign file with every key, as ``imdob campaign --help`` shows it.
EXAMPLE = """\
name = "robustness"          # default: the file's name without .toml
description = "sigma x mu over +-10 % link parameters and a payload"
scenario = "mine.toml"       # relative to this file; default: the paper scenario
seed = 2026                  # makes every random draw reproducible (default 0)
samples = 20                 # random draws per grid point (default 1)
controllers = ["proposed"]   # proposed, chen, dob, eso, ct (default: the proposed controller)
outputs = ["simulation", "loop", "a_psi"]   # the default; "sample_period" can be added

[grid]                       # every combination of these values
sigma = [0.1, 0.03, 0.01]    # short for observer.internal_model.sigma
"observer.internal_model.mu" = { low = 20, high = 100, num = 5, spacing = "log" }
"observer.internal_model.alpha_poles" = [-0.5, -1, -2]   # a number puts every root there

[random]                     # drawn anew for each sample
"plant.actual.*" = { distribution = "uniform", low = 0.9, high = 1.1, relative = true }
"plant.actual.payload" = { distribution = "uniform", low = 0, high = 0.5 }   # kg at the tip

[random."disturbance.frequency_scale"]   # frequency mismatch; a table may also be written so
distribution = "normal"      # truncated to [low, high]
mean = 1
std = 0.01
low = 0.97
high = 1.03
"""
#: What a case can compute besides its status and wall time.
OUTPUTS: tuple[str, ...] = ("simulation", "loop", "a_psi", "sample_period")
#: What it computes unless the file says otherwise.
DEFAULT_OUTPUTS: tuple[str, ...] = ("simulation", "loop", "a_psi")
#: Random distributions.
DISTRIBUTIONS: tuple[str, ...] = ("uniform", "loguniform", "normal", "integers")
#: Most cases a campaign runs without ``--yes``.
MAX_CASES = 1_000_000
#: Most values one grid axis may have, with ``--yes`` too (counted before the axis is built).
MAX_AXIS_VALUES = 1_000_000
#: Version of the campaign definition (part of the fingerprint).
FORMAT = 1

_FILE_KEYS = (
    "name",
    "description",
    "scenario",
    "seed",
    "samples",
    "controllers",
    "outputs",
    "grid",
    "random",
)
_RANGE_KEYS = ("low", "high", "num", "spacing")
_RANDOM_KEYS = ("distribution", "low", "high", "mean", "std", "relative")
_ALIASES = {"imdob": "proposed"}


def controllers_known() -> tuple[str, ...]:
    """The controllers a campaign can run: every registered observer, then ``ct`` (``imdob`` is
    read as ``proposed``); read from :data:`imdob.observer.OBSERVERS` when a file is loaded."""
    return (*OBSERVERS.names, "ct")


@dataclass(frozen=True)
class GridAxis:
    """One grid axis: a scenario key and the values it takes, in order."""

    key: str
    kind: str
    values: tuple[Any, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"key": self.key, "kind": self.kind, "values": list(self.values)}

    def describe(self) -> str:
        """``0.1, 0.03, 0.01`` (long axes shortened)."""
        shown = [cell_text(v) for v in self.values]
        if len(shown) > 8:
            shown = [*shown[:3], "...", *shown[-2:]]
        return ", ".join(shown) + f" ({len(self.values)} values)"


@dataclass(frozen=True)
class RandomAxis:
    """One random axis: a number key and its distribution.

    ``relative`` axes multiply ``base`` (the scenario's value) by the draw.
    """

    key: str
    kind: str
    distribution: str
    low: float
    high: float
    base: float
    relative: bool = False
    mean: float | None = None
    std: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "key": self.key,
            "kind": self.kind,
            "distribution": self.distribution,
            "low": self.low,
            "high": self.high,
            "mean": self.mean,
            "std": self.std,
            "relative": self.relative,
            "base": self.base,
        }

    def describe(self) -> str:
        """``uniform on [0.9, 1.1] x 3.3`` and the like."""
        shape = self.distribution
        if shape == "normal":
            shape = f"normal(mean {self.mean:g}, std {self.std:g})"
        text = f"{shape} on [{self.low:g}, {self.high:g}]"
        return text + (f" x {self.base:g} (the scenario's value)" if self.relative else "")


@dataclass(frozen=True, repr=False)
class Campaign(Displayed):
    """A parsed, checked campaign file. Build with :func:`load_campaign`.

    Attributes
    ----------
    name, description : str
        For the report.
    source : str
        The campaign file.
    text : str
        Its text (kept in the results folder).
    scenario : Scenario
        The base scenario.
    mapping : dict
        ``scenario`` as a complete TOML mapping (:func:`~imdob.campaign.keys.scenario_mapping`).
    grid, random : tuple
        :class:`GridAxis` and :class:`RandomAxis` in file order (patterns expanded).
    seed, samples : int
        Campaign seed and random draws per grid point.
    controllers, outputs : tuple of str
        From :func:`controllers_known` and :data:`OUTPUTS`.
    """

    name: str
    description: str
    source: str
    text: str = field(repr=False)
    scenario: Scenario = field(repr=False)
    mapping: dict[str, Any] = field(repr=False, compare=False)
    grid: tuple[GridAxis, ...]
    random: tuple[RandomAxis, ...]
    seed: int
    samples: int
    controllers: tuple[str, ...]
    outputs: tuple[str, ...]

    @property
    def shape(self) -> tuple[int, ...]:
        """Number of values of each grid axis."""
        return tuple(len(a.values) for a in self.grid)

    @property
    def grid_points(self) -> int:
        """Number of grid points (1 without grid axes)."""
        return math.prod(self.shape)

    @property
    def cases(self) -> int:
        """Grid points x samples x controllers."""
        return self.grid_points * self.samples * len(self.controllers)

    @property
    def axis_keys(self) -> tuple[str, ...]:
        """Grid keys, then random keys."""
        return tuple(a.key for a in self.grid) + tuple(a.key for a in self.random)

    def definition(self) -> dict[str, Any]:
        """Everything that decides the cases and their results (not name nor description)."""
        return {
            "format": FORMAT,
            "scenario": self.mapping,
            "grid": [a.to_dict() for a in self.grid],
            "random": [a.to_dict() for a in self.random],
            "seed": self.seed,
            "samples": self.samples,
            "controllers": list(self.controllers),
            "outputs": list(self.outputs),
        }

    @property
    def fingerprint(self) -> str:
        """SHA-256 of :meth:`definition`: equal fingerprints, equal cases."""
        text = json.dumps(self.definition(), sort_keys=True, default=cell_text)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    def _display(self) -> Display:
        return f"campaign {self.name} on {self.scenario.name}", [
            (
                "cases",
                f"{self.cases} ({self.grid_points} grid points x {self.samples} samples x "
                f"{len(self.controllers)} controllers)",
            ),
            ("grid", {a.key: len(a.values) for a in self.grid}),
            ("random", tuple(a.key for a in self.random)),
            ("controllers", self.controllers),
            ("outputs", self.outputs),
            ("seed", self.seed),
        ]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "name": self.name,
            "description": self.description,
            "source": self.source,
            "fingerprint": self.fingerprint,
            "cases": self.cases,
            "grid_points": self.grid_points,
            **{k: v for k, v in self.definition().items() if k != "scenario"},
            "scenario": self.scenario.name,
        }


# ---------------------------------------------------------------------------- loading
def load_campaign(
    path: str | Path, scenario: str | Path | None = None, *, max_cases: int | None = MAX_CASES
) -> Campaign:
    """Read and check a campaign file.

    The cases are counted from the file before any axis is built (a range's ``num``, a
    list's length): a campaign of more than ``max_cases`` cases, or a grid axis of more than
    :data:`MAX_AXIS_VALUES` values, is refused at once.

    Parameters
    ----------
    path : str or Path
        The campaign TOML file.
    scenario : str or Path, optional
        Base scenario file; overrides the file's ``scenario`` key (which is relative to the
        campaign file).
    max_cases : int or None
        Most cases accepted (``None``: no limit but :data:`MAX_AXIS_VALUES` per axis; the
        command line's ``--yes``).

    Returns
    -------
    Campaign

    Raises
    ------
    InputError
        A missing or invalid file, an unknown key (the message names the closest one), an empty
        or reversed range, a distribution without bounds, or a value that breaks a scenario
        rule.
    """
    file = Path(path)
    if not file.is_file():
        raise InputError.rule("campaign FILE", "be an existing file", str(path))
    try:
        text = file.read_text(encoding="utf-8")
        data = parse_toml(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"campaign FILE must be valid TOML, got {str(path)!r}: {exc}") from None
    except UnicodeDecodeError:
        raise InputError.rule("campaign FILE", "be a UTF-8 text file", str(path)) from None
    except OSError as exc:
        raise InputError(
            f"campaign FILE must be a readable file, got {str(path)!r}: {exc.strerror}"
        ) from None
    _check_names("campaign key", data, _FILE_KEYS)
    _count_first(data, max_cases)
    if scenario is None and "scenario" in data:
        scenario = file.parent / _text(data["scenario"], "scenario")
    controllers = _choices(
        data.get("controllers", ["proposed"]), "controllers", controllers_known()
    )
    base = load_scenario(scenario)
    for observer in controllers:  # its table, so its parameters can be axes (defaults kept)
        if observer in OBSERVERS:
            base = base.with_observer(base.observer(observer))
    mapping = scenario_mapping(base)
    keys = parameter_keys(mapping)
    grid = tuple(
        _grid_axis(resolve_key(name, keys, "grid axis"), value, mapping, keys)
        for name, value in _axes(data.get("grid", {}), "grid", _RANGE_KEYS).items()
    )
    random = tuple(
        axis
        for name, spec in _axes(data.get("random", {}), "random", _RANDOM_KEYS).items()
        for axis in _random_axes(name, spec, mapping, keys)
    )
    seen: set[str] = set()
    for key in [a.key for a in grid] + [a.key for a in random]:
        if key in seen:
            raise InputError.rule("axis", "be given once (in [grid] or [random])", key)
        seen.add(key)
    seed = parse_integer("seed", data.get("seed", 0), low=0)
    samples = parse_integer("samples", data.get("samples", 1), low=1)
    if samples > 1 and not random:
        raise InputError.rule(
            "samples", "be 1 without [random] axes (the cases would repeat)", samples
        )
    name = _text(data.get("name", file.stem), "name")
    if not name or not name.isprintable() or any(c in name for c in "/\\"):
        raise InputError.rule("name", "be a plain name (no '/', '\\' or control characters)", name)
    outputs = _choices(data.get("outputs", list(DEFAULT_OUTPUTS)), "outputs", OUTPUTS)
    return Campaign(
        name=name,
        description=_text(data.get("description", ""), "description"),
        source=str(file),
        text=text,
        scenario=base,
        mapping=mapping,
        grid=grid,
        random=random,
        seed=seed,
        samples=samples,
        controllers=controllers,
        outputs=outputs,
    )


def _count_first(data: Mapping[str, Any], max_cases: int | None) -> None:
    """Refuse too many cases from the counts the file gives, before anything is built."""
    sizes: list[int] = []
    for name, spec in _axes(data.get("grid", {}), "grid", _RANGE_KEYS).items():
        if isinstance(spec, Mapping) and "num" in spec:
            size = parse_integer(f"grid.{name}.num", spec["num"], low=2)
        elif isinstance(spec, list):
            size = len(spec)
        else:
            continue  # refused with its own rule when the axis is built
        if size > MAX_AXIS_VALUES:
            raise InputError.rule(
                f"grid.{name}", f"have at most {MAX_AXIS_VALUES} values (counted first)", size
            )
        sizes.append(size)
    grid_points = math.prod(sizes)
    samples = parse_integer("samples", data.get("samples", 1), low=1)
    controllers = data.get("controllers", ["proposed"])
    n_controllers = len(controllers) if isinstance(controllers, list) else 1
    cases = grid_points * samples * n_controllers
    if max_cases is not None and cases > max_cases:
        raise InputError(
            f"campaign FILE must have at most {max_cases} cases without --yes, got {cases} "
            f"({grid_points} grid points x {samples} draws x {n_controllers} controllers; "
            "counted before the grid is built)"
        )


def _check_names(what: str, table: Mapping[str, Any], known: tuple[str, ...]) -> None:
    for key in table:
        if key not in known:
            close = difflib.get_close_matches(key, known, n=1, cutoff=0.0)
            hint = f" (closest: {close[0]!r})" if close else ""
            raise InputError.rule(what, f"be one of {', '.join(known)}{hint}", key)


def _axes(table: Any, section: str, leaf_keys: tuple[str, ...]) -> dict[str, Any]:
    """``{axis name: spec}`` of a ``[grid]`` or ``[random]`` table; unquoted dotted names
    (``observer.chen.c = ...``) arrive as nested tables and are joined again."""
    if not isinstance(table, Mapping):
        raise InputError.rule(section, "be a table of axes", table)
    out: dict[str, Any] = {}

    def walk(node: Mapping[str, Any], prefix: str) -> None:
        for key, value in node.items():
            name = f"{prefix}.{key}" if prefix else key
            leaf = not isinstance(value, Mapping) or any(k in value for k in leaf_keys)
            if leaf:
                out[name] = value
            else:
                walk(value, name)

    walk(table, "")
    return out


def _grid_axis(key: str, spec: Any, mapping: dict[str, Any], keys: dict[str, str]) -> GridAxis:
    kind = keys[key]
    label = f"grid.{key}"
    checked: tuple[Any, ...]
    if isinstance(spec, Mapping):
        if kind != "number":
            raise InputError.rule(label, "be a list of values (a range needs a number key)", spec)
        values = _range(spec, label)
        checked = (values[0], values[-1])
    elif isinstance(spec, list):
        if not spec:
            raise InputError.rule(label, "have at least one value", spec)
        values = tuple(_grid_value(v, kind, f"{label}[{i}]") for i, v in enumerate(spec))
        checked = values
    else:
        raise InputError.rule(label, "be a list of values or a range {low, high, num}", spec)
    texts = [cell_text(v) for v in values]
    if len(set(texts)) != len(texts):
        repeated = next(t for t in texts if texts.count(t) > 1)
        raise InputError.rule(label, "not repeat a value", repeated)
    for value in checked:
        _check_value(mapping, key, value, label)
    return GridAxis(key, kind, values)


def _range(spec: Mapping[str, Any], label: str) -> tuple[float, ...]:
    _check_names(f"{label} range key", spec, _RANGE_KEYS)
    for k in ("low", "high", "num"):
        if k not in spec:
            raise InputError.rule(
                f"{label}.{k}", "be given (a range is {low, high, num})", "nothing"
            )
    low = parse_expression(f"{label}.low", spec["low"])
    high = parse_expression(f"{label}.high", spec["high"])
    num = parse_integer(f"{label}.num", spec["num"], low=2)
    spacing = spec.get("spacing", "linear")
    if spacing not in ("linear", "log"):
        raise InputError.rule(f"{label}.spacing", "be 'linear' or 'log'", spacing)
    _ordered(label, low, high)
    if spacing == "log":
        require_positive(f"{label}.low (log spacing)", low)
        return tuple(float(v) for v in np.geomspace(low, high, num))
    return tuple(float(v) for v in np.linspace(low, high, num))


def _grid_value(value: Any, kind: str, label: str) -> Any:
    if kind == "number":
        return parse_expression(label, value)
    if kind == "integer":
        return parse_integer(label, value)
    if kind == "text":
        return _text(value, label)
    if kind == "poles" and not isinstance(value, list):
        return parse_expression(label, value)
    if not isinstance(value, list) or not value:
        raise InputError.rule(label, "be a non-empty array of numbers", value)
    if kind == "numbers":
        return tuple(parse_expression(f"{label}[{i}]", v) for i, v in enumerate(value))
    return tuple(_root(v, f"{label}[{i}]") for i, v in enumerate(value))


def _root(value: Any, label: str) -> complex:
    if isinstance(value, Mapping):
        _check_names(f"{label} key", value, ("re", "im"))
        return complex(
            parse_expression(f"{label}.re", value.get("re", 0.0)),
            parse_expression(f"{label}.im", value.get("im", 0.0)),
        )
    return complex(parse_expression(label, value))


def _random_axes(
    name: str, spec: Any, mapping: dict[str, Any], keys: dict[str, str]
) -> list[RandomAxis]:
    label = f"random.{name}"
    if not isinstance(spec, Mapping):
        raise InputError.rule(label, "be a table {distribution, low, high}", spec)
    _check_names(f"{label} key", spec, _RANDOM_KEYS)
    numeric = [k for k, kind in keys.items() if kind in ("number", "integer")]
    if any(c in name for c in "*?["):
        targets = [k for k in numeric if fnmatch.fnmatchcase(k, name) and k not in DERIVED]
        if not targets:
            close = difflib.get_close_matches(name, numeric, n=1, cutoff=0.0)
            raise InputError.rule(
                "random axis", f"match a number key (closest: {close[0]!r})", name
            )
    else:
        targets = [resolve_key(name, keys, "random axis")]
    distribution = spec.get("distribution")
    if distribution not in DISTRIBUTIONS:
        raise InputError.rule(
            f"{label}.distribution",
            f"be one of {', '.join(DISTRIBUTIONS)}",
            distribution if distribution is not None else "nothing",
        )
    for k in ("low", "high"):
        if k not in spec:
            raise InputError.rule(
                f"{label}.{k}", "be given (a distribution needs bounds)", "nothing"
            )
    relative = spec.get("relative", False)
    if not isinstance(relative, bool):
        raise InputError.rule(f"{label}.relative", "be true or false", relative)
    low: float
    high: float
    if distribution == "integers":
        low, high = (parse_integer(f"{label}.{k}", spec[k]) for k in ("low", "high"))
        if relative:
            raise InputError.rule(f"{label}.relative", "be false for integers", relative)
    else:
        low, high = (parse_expression(f"{label}.{k}", spec[k]) for k in ("low", "high"))
    _ordered(label, low, high)
    mean = std = None
    if distribution == "normal":
        for k in ("mean", "std"):
            if k not in spec:
                raise InputError.rule(
                    f"{label}.{k}", "be given for a normal distribution", "nothing"
                )
        mean = parse_expression(f"{label}.mean", spec["mean"])
        std = require_positive(f"{label}.std", parse_expression(f"{label}.std", spec["std"]))
        if not low <= mean <= high:
            raise InputError.rule(
                f"{label}.mean", f"lie in [low, high] = [{low:g}, {high:g}]", mean
            )
    elif "mean" in spec or "std" in spec:
        raise InputError.rule(label, "give mean and std only for a normal distribution", name)
    if distribution == "loguniform":
        require_positive(f"{label}.low (loguniform)", low)
    axes = []
    for key in targets:
        kind = keys[key]
        wanted = "integer" if distribution == "integers" else "number"
        if kind != wanted:
            rule = {
                "integer": "use distribution = 'integers' on an integer key",
                "number": "use a continuous distribution on a number key",
            }.get(kind, "name a number key")
            raise InputError.rule(label, rule, key)
        base = float(base_value(mapping, key))
        if relative and base == 0:
            raise InputError.rule(
                f"{label}.relative", f"apply to a non-zero value ({key} is 0)", relative
            )
        axis = RandomAxis(key, kind, distribution, low, high, base, relative, mean, std)
        for bound in (low, high):
            value = base * bound if relative else bound
            _check_value(mapping, key, int(value) if kind == "integer" else value, label)
        axes.append(axis)
    return axes


def _check_value(mapping: dict[str, Any], key: str, value: Any, label: str) -> None:
    """``value`` at ``key`` must make a valid scenario (on its own)."""
    try:
        build_scenario(mapping, {key: value}, "check")
    except InputError as exc:
        raise InputError(f"{label} = {cell_text(value)} breaks a scenario rule: {exc}") from None


def _ordered(label: str, low: float, high: float) -> None:
    if not low < high:
        raise InputError(
            f"{label} must have low < high (an empty or reversed range), got low = {low!r}, "
            f"high = {high!r}"
        )


def _text(value: Any, label: str) -> str:
    if not isinstance(value, str):
        raise InputError.rule(label, "be a string", value)
    return value


def _choices(value: Any, label: str, known: tuple[str, ...]) -> tuple[str, ...]:
    if not isinstance(value, list) or not value:
        raise InputError.rule(label, f"be a non-empty list of {', '.join(known)}", value)
    out: list[str] = []
    for item in value:
        name = _ALIASES.get(item, item) if isinstance(item, str) else item
        if name not in known:
            raise InputError.rule(label, f"hold only {', '.join(known)}", item)
        if name in out:
            raise InputError.rule(label, "not repeat a name", item)
        out.append(name)
    return tuple(out)
