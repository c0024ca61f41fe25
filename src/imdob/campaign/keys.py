"""Scenario keys for campaign axes: the scenario as a TOML mapping, key paths, values, TOML text.

A campaign varies a scenario key by key, with the names ``imdob scenario`` prints:
``observer.internal_model.sigma``, ``observer.chen.c``, ``plant.actual.m2``,
``simulation.t_final``, ``initial.q[1]``, ``disturbance[0].sinusoids[2].frequency`` (``[i]``
indexes an array, from 0). A name may be shortened to its last part when that is unique
(``sigma``, ``mu``, ``c``, ``t_final``; ``m1`` is not: there is a nominal and an actual one;
nor ``order`` when the scenario has both ``[observer.dob]`` and ``[observer.eso]``). The names
from before observers had their own tables (``controller.sigma``, ``controller.chen_c``,
``chen_c``, ... of :data:`~imdob.scenario.model.LEGACY_OBSERVER_KEYS`) are read as the new ones,
with a deprecation note (a :class:`FutureWarning`), for this release.

:func:`scenario_mapping` writes a :class:`~imdob.scenario.model.Scenario` back as the complete
TOML mapping :func:`~imdob.scenario.model.scenario_from_mapping` reads: every observer the
scenario configures in its ``[observer.<table>]``, the internal-model observer's
``frequencies`` and ``alpha_poles`` explicit: the internal model of every case is the base
scenario's unless an axis changes it, so an axis on a disturbance frequency is a frequency
*mismatch*; the actual arm's ``friction``, ``actuator`` and ``engine`` are written when the
scenario has them. Derived keys have no field of their own (:data:`DERIVED`):

``plant.actual.payload``
    A point mass [kg] at the tip of link 2 of the actual arm: ``m2``, ``lc2`` and ``I2``
    (about the new centre of mass, parallel-axis theorem) change, the model does not.
``disturbance.frequency_scale``
    A factor on every disturbance frequency (``1`` = the scenario's).
``plant.actual.friction_viscous``, ``plant.actual.friction_coulomb``
    Viscous ``b`` [N m s/rad] or Coulomb ``f_c`` [N m] friction, the same on every joint of the
    actual arm (``[plant.actual.friction]``; its other keys as in the scenario, or their
    defaults). Base value: the scenario's on the first joint (0 without friction).
``plant.actual.actuator_lag``
    A first-order torque lag ``T_a`` [s], the same on every joint (``[plant.actual.actuator]``);
    ``0``: none. Base value: the scenario's on the first joint (0 without a lag).

:func:`scenario_toml` writes a mapping as TOML text that ``imdob simulate --scenario`` reads back
to the same scenario.
"""

from __future__ import annotations

import copy
import difflib
import re
import warnings
from collections.abc import Mapping
from typing import Any

from imdob.errors import InputError
from imdob.scenario.model import (
    LEGACY_OBSERVER_KEYS,
    Scenario,
    Signal,
    legacy_note,
    scenario_from_mapping,
)

#: Derived keys, with what they do.
DERIVED: dict[str, str] = {
    "plant.actual.payload": "point mass [kg] at the tip of link 2 of the actual arm",
    "disturbance.frequency_scale": "factor on every disturbance frequency",
    "plant.actual.friction_viscous": "viscous friction [N m s/rad] on every joint (actual arm)",
    "plant.actual.friction_coulomb": "Coulomb friction [N m] on every joint (actual arm)",
    "plant.actual.actuator_lag": "first-order torque lag [s] on every joint, 0 none",
}
#: Derived friction keys -> the key of ``[plant.actual.friction]`` they set on every joint.
_FRICTION = {
    "plant.actual.friction_viscous": "viscous",
    "plant.actual.friction_coulomb": "coulomb",
}
_LAG = "plant.actual.actuator_lag"
_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")
_FIXED = ("name", "description")
#: The roots of the internal-model observer's filter polynomial (kind ``poles``).
_POLES = "observer.internal_model.alpha_poles"


# ---------------------------------------------------------------------------- mapping
def scenario_mapping(scenario: Scenario) -> dict[str, Any]:
    """The complete TOML mapping of ``scenario`` (every key explicit).

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> s = load_scenario()
    >>> m = scenario_mapping(s)
    >>> m["observer"]["internal_model"]["frequencies"], m["observer"]["chen"]
    ([0.0, 2.0, 3.0, 5.0], {'c': 1000.0})
    >>> scenario_from_mapping(m) == s
    True
    """
    return {
        "name": scenario.name,
        "description": scenario.description,
        "plant": {
            "gravity": scenario.gravity,
            "inertia_model": scenario.inertia_model,
            "nominal": scenario.nominal.to_dict(),
            "actual": {**scenario.actual.to_dict(), **_physics(scenario)},
        },
        "reference": [_signal(s) for s in scenario.reference],
        "disturbance": [_signal(s) for s in scenario.disturbance],
        "controller": {"kp": scenario.kp, "kd": scenario.kd},
        "observer": {o.table: o.to_table() for o in scenario.configured_observers},
        "initial": {"q": list(scenario.q0), "dq": list(scenario.dq0)},
        "simulation": {
            "t_final": scenario.t_final,
            "samples": scenario.samples,
            "rtol": scenario.rtol,
            "atol": scenario.atol,
        },
    }


def _physics(scenario: Scenario) -> dict[str, Any]:
    """``friction``, ``actuator`` and ``engine`` of ``[plant.actual]``, those the scenario has."""
    out: dict[str, Any] = {}
    if scenario.friction is not None:
        table = scenario.friction.to_dict()
        out["friction"] = {k: v for k, v in table.items() if v is not None}
    if scenario.actuator is not None:
        out["actuator"] = scenario.actuator.to_dict()
    if scenario.engine != "imdob":
        out["engine"] = scenario.engine
    return out


def _signal(signal: Signal) -> dict[str, Any]:
    return {
        "offset": signal.offset,
        "sinusoids": [
            {"amplitude": s.amplitude, "frequency": s.frequency, "phase": s.phase}
            for s in signal.sinusoids
        ],
    }


def _root(p: complex) -> float | dict[str, float]:
    return p.real if p.imag == 0 else {"re": p.real, "im": p.imag}


# ---------------------------------------------------------------------------- keys
def parameter_keys(mapping: Mapping[str, Any]) -> dict[str, str]:
    """``{key: kind}`` for every key of ``mapping`` an axis may vary, then :data:`DERIVED`.

    Kinds: ``number``, ``integer`` (``simulation.samples``), ``text``
    (``plant.inertia_model``), ``numbers`` (an array such as ``initial.q``; its elements
    ``initial.q[0]`` are numbers) and ``poles`` (``observer.internal_model.alpha_poles``).

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> keys = parameter_keys(scenario_mapping(load_scenario()))
    >>> keys["observer.internal_model.sigma"], keys["observer.chen.c"], keys["initial.q[1]"]
    ('number', 'number', 'number')
    >>> keys["simulation.samples"], keys["observer.internal_model.alpha_poles"]
    ('integer', 'poles')
    """
    keys: dict[str, str] = {}

    def walk(value: Any, path: str) -> None:
        if isinstance(value, Mapping):
            for k, v in value.items():
                if path or k not in _FIXED:
                    walk(v, f"{path}.{k}" if path else k)
        elif path == _POLES:
            keys[path] = "poles"
        elif isinstance(value, list) and all(isinstance(v, Mapping) for v in value):
            for i, v in enumerate(value):  # arrays of tables (also an empty array)
                walk(v, f"{path}[{i}]")
        elif isinstance(value, list):
            keys[path] = "numbers"
            for i in range(len(value)):
                keys[f"{path}[{i}]"] = "number"
        elif isinstance(value, str):
            keys[path] = "text"
        elif isinstance(value, int):
            keys[path] = "integer"
        else:
            keys[path] = "number"

    walk(mapping, "")
    keys.update(dict.fromkeys(DERIVED, "number"))
    return keys


def resolve_key(name: object, keys: Mapping[str, str], parameter: str) -> str:
    """The full key that ``name`` means: itself, or the one key ending in ``.name``.

    An old name of an observer key (``controller.sigma``, ``controller.frequencies[1]``,
    ``chen_c``: :data:`~imdob.scenario.model.LEGACY_OBSERVER_KEYS`) is read as its new one
    (``observer.internal_model.sigma``, ...) with one deprecation note, a
    :class:`FutureWarning` naming both.

    Raises
    ------
    InputError
        An ambiguous short name (the message lists the candidates) or no such key (the message
        names the closest one, by :func:`difflib.get_close_matches`).

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> keys = parameter_keys(scenario_mapping(load_scenario()))
    >>> resolve_key("sigma", keys, "grid axis")
    'observer.internal_model.sigma'
    >>> resolve_key("observer.internal_model.sigmma", keys, "grid axis")
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: grid axis must name a scenario key as `imdob scenario` prints it \
(closest: 'observer.internal_model.sigma'), got 'observer.internal_model.sigmma'
    """
    if not isinstance(name, str) or not name:
        raise InputError.rule(
            parameter, "be a scenario key such as 'observer.internal_model.sigma'", name
        )
    name = _renamed(name, parameter)
    if name in keys:
        return name
    matches = [k for k in keys if k.endswith("." + name)]
    if len(matches) == 1:
        return matches[0]
    if matches:
        listing = ", ".join(repr(m) for m in matches)
        raise InputError.rule(parameter, f"name one scenario key (one of {listing})", name)
    names = {k: k for k in keys}
    for k in keys:
        names.setdefault(k.rpartition(".")[2], k)
    close = difflib.get_close_matches(name, list(names), n=1, cutoff=0.0)
    hint = f" (closest: {names[close[0]]!r})" if close else ""
    raise InputError.rule(
        parameter, f"name a scenario key as `imdob scenario` prints it{hint}", name
    )


def _renamed(name: str, parameter: str) -> str:
    """``name``, or the new key of an old observer key's name (with its deprecation note)."""
    head, bracket, index = name.partition("[")
    old = head.removeprefix("controller.")
    if old not in LEGACY_OBSERVER_KEYS:
        return name
    table, key = LEGACY_OBSERVER_KEYS[old]
    if old == head == key:  # a short name, the same in both spellings (sigma, mu, ...)
        return name
    new = f"observer.{table}.{key}{bracket}{index}"
    warnings.warn(legacy_note(parameter, name, new), FutureWarning, stacklevel=3)
    return new


def split_path(key: str) -> list[str | int]:
    """``"disturbance[0].sinusoids[1].frequency"`` -> ``["disturbance", 0, "sinusoids", 1,
    "frequency"]``."""
    parts: list[str | int] = []
    for segment in key.split("."):
        match = _SEGMENT.match(segment)
        if match is None:
            raise InputError.rule("key", "be a dotted scenario key", key)
        parts.append(match.group(1))
        parts += [int(i) for i in re.findall(r"\[(\d+)\]", match.group(2))]
    return parts


def base_value(mapping: Mapping[str, Any], key: str) -> Any:
    """The value of ``key`` in ``mapping`` (derived keys: ``0`` payload, ``1`` scale, the first
    joint's friction or lag, ``0`` without)."""
    actual = mapping["plant"]["actual"]
    if key in _FRICTION:
        return actual["friction"][_FRICTION[key]][0] if "friction" in actual else 0.0
    if key == _LAG:
        return actual["actuator"]["time_constant"][0] if "actuator" in actual else 0.0
    if key in DERIVED:
        return 0.0 if key == "plant.actual.payload" else 1.0
    node: Any = mapping
    for part in split_path(key):
        node = node[part]
    return node


# ---------------------------------------------------------------------------- values
def apply_values(mapping: Mapping[str, Any], values: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of ``mapping`` with ``values`` (``{key: value}``) set; derived keys last.

    A number for ``observer.internal_model.alpha_poles`` puts every root there; a sequence gives
    the roots.
    """
    out = copy.deepcopy(dict(mapping))
    for key, value in values.items():
        if key in DERIVED:
            continue
        parts = split_path(key)
        node: Any = out
        for part in parts[:-1]:
            node = node[part]
        node[parts[-1]] = _stored(key, value, node[parts[-1]])
    if "plant.actual.payload" in values:
        _add_payload(out["plant"]["actual"], values["plant.actual.payload"])
    if "disturbance.frequency_scale" in values:
        scale = values["disturbance.frequency_scale"]
        if not scale > 0:
            raise InputError.rule("disturbance.frequency_scale", "be > 0", scale)
        for signal in out["disturbance"]:
            for s in signal["sinusoids"]:
                s["frequency"] = s["frequency"] * scale
    _set_physics(out, values)
    return out


def _set_physics(mapping: dict[str, Any], values: Mapping[str, Any]) -> None:
    """The derived friction and lag keys of ``values``, each the same on every joint."""
    actual, n = mapping["plant"]["actual"], len(mapping["initial"]["q"])
    for key, name in _FRICTION.items():
        if key in values:
            table = actual.setdefault("friction", {"viscous": [0.0] * n, "coulomb": [0.0] * n})
            table[name] = [values[key]] * n
    if _LAG in values:
        lag = values[_LAG]
        if not lag >= 0:
            raise InputError.rule(_LAG, "be >= 0 (0: no lag)", lag)
        if lag == 0:
            actual.pop("actuator", None)
        else:
            actual["actuator"] = {"time_constant": [lag] * n}


def _stored(key: str, value: Any, current: Any) -> Any:
    if key != _POLES:
        return list(value) if isinstance(value, tuple) else value
    if isinstance(value, int | float):
        return [float(value)] * len(current)
    return [_root(complex(p)) for p in value]


def _add_payload(links: dict[str, Any], payload: float) -> None:
    """Point mass ``payload`` at the tip of link 2: new ``m2``, ``lc2``, ``I2`` (about the new
    centre of mass)."""
    if not payload >= 0:
        raise InputError.rule("plant.actual.payload", "be >= 0", payload)
    if payload == 0:
        return
    m2, lc2, l2 = links["m2"], links["lc2"], links["l2"]
    mass = m2 + payload
    centre = (m2 * lc2 + payload * l2) / mass
    links["I2"] = links["I2"] + m2 * (lc2 - centre) ** 2 + payload * (l2 - centre) ** 2
    links["m2"], links["lc2"] = mass, centre


def build_scenario(mapping: Mapping[str, Any], values: Mapping[str, Any], name: str) -> Scenario:
    """The scenario of ``mapping`` with ``values`` set, named ``name`` (validated)."""
    data = apply_values(mapping, values)
    data["name"] = name
    return scenario_from_mapping(data)


def cell_text(value: Any) -> str:
    """A value as one short line: numbers as ``repr``, complex as ``-2+1j``, arrays ``[a, b]``."""
    if isinstance(value, list | tuple):
        return "[" + ", ".join(cell_text(v) for v in value) + "]"
    if isinstance(value, complex):
        return f"{value.real!r}{value.imag:+}j" if value.imag else repr(value.real)
    return value if isinstance(value, str) else repr(value)
