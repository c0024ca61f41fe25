"""The ``[design]`` scenario table: the requirements ``imdob design`` designs for.

Only the validation lives here (no NumPy); the search is :mod:`imdob.design`. The table holds
the digital implementation the design must work in (the keys of ``[digital]``: sample rate,
discretization, delay, torque limits, sensor noise, encoder resolution) and what it must cover
and how it is judged (the keys below). :data:`TOML_EXAMPLE` lists every key with its default.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from imdob.errors import InputError, unknown_key
from imdob.scenario.digital import DEFAULTS as DIGITAL_DEFAULTS
from imdob.scenario.digital import DigitalSettings, digital_from_mapping
from imdob.scenario.expressions import parse_integer, parse_value

#: The design's own keys with their defaults, as a scenario file writes them (the keys of
#: ``[digital]`` are accepted too; two defaults differ from ``[digital]``'s: ``delay = 1``, a
#: real controller computes, and ``method = "tustin"``: the zero-order-hold equivalent of the
#: internal-model controller ``C(s) = 1 / (1 - Q_chi)``, fed the sampled (not held)
#: ``r = tau_r - tau_p-hat``, tracks the paper arm's reference with an error of order ``Ts``
#: (1.9e-3 rad at 1 kHz with the model exact and no disturbance, 4.2e-4 at 4 kHz;
#: tests/design/test_zoh_tracking.py) that the bilinear
#: equivalent does not have (3.5e-5 rad at both rates, the continuous loop's);
#: docs/theory.md, section 15).
TOML_EXAMPLE = """\
[design]
sample_rate = 1000.0          # Hz (and every other key of [digital]: torque_limits,
method = "tustin"             # encoder_resolution, angle_noise, ...); tustin, not zoh: the
delay = 1                     # zoh C(s) fed by a sampled r tracks with an O(Ts) error
radius_margin = 0.5           # 1 - rho at least this share of computed torque's own 1 - rho
inertia_scale = 1.0           # cover the actual inertia at geodesic scales 0, s/2 and s
mismatch_band = 0.02          # cover true frequencies within +-2 % of the model's
configurations = 3            # configurations sampled along the reference
observers = []                # observers to tune (empty = every registered one)
finalists = 3                 # candidates per observer confirmed by sampled-data runs
time_budget = 120.0           # s for the whole search (reported when hit)
"""
_OWN: dict[str, Any] = tomllib.loads(TOML_EXAMPLE)["design"]
for _key in ("sample_rate", "method", "delay"):
    _OWN.pop(_key)
#: Every key the table accepts.
KEYS = set(_OWN) | set(DIGITAL_DEFAULTS)
#: The largest ``time_budget`` [s].
MAX_TIME_BUDGET = 3600.0
#: The most configurations sampled along the reference.
MAX_CONFIGURATIONS = 64


@dataclass(frozen=True)
class DesignRequirements:
    """What ``imdob design`` must meet (the ``[design]`` table, validated).

    Parameters
    ----------
    digital : DigitalSettings
        The implementation the design is for (rate, method, delay, limits, sensors).
    radius_margin : float
        Hard constraint on the sampled loop's spectral radius ``rho`` at every uncertainty
        sample: ``1 - rho >= radius_margin (1 - rho_ct)``, with ``rho_ct`` computed torque's
        alone at that sample (its outer-loop poles, ``e^(-5 Ts)`` on the paper arm, bound every
        design: a margin on ``1 - rho`` itself would exclude every design at a high rate);
        in ``(0, 1]``: 0.5 keeps at least half of computed torque's slowest decay per sample.
    inertia_scale : float
        The actual inertia is covered at the geodesic scales ``0`` (the model), ``s / 2`` and
        ``s`` (``1``: the scenario's actual arm); ``>= 0``.
    mismatch_band : float
        True disturbance frequencies within ``(1 +- m)`` times the model's are covered
        (``m`` in ``[0, 0.5]``).
    configurations : int
        Configurations sampled along the reference (``1 .. 64``).
    observers : tuple of str
        The observers to tune (empty: every registered one).
    finalists : int
        Candidates per observer confirmed by sampled-data runs (``1 .. 10``).
    time_budget : float
        Seconds for the search, ``(0, 3600]``.
    """

    digital: DigitalSettings
    radius_margin: float = 0.5
    inertia_scale: float = 1.0
    mismatch_band: float = 0.02
    configurations: int = 3
    observers: tuple[str, ...] = ()
    finalists: int = 3
    time_budget: float = 120.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "digital": self.digital.to_dict(),
            "radius_margin": self.radius_margin,
            "inertia_scale": self.inertia_scale,
            "mismatch_band": self.mismatch_band,
            "configurations": self.configurations,
            "observers": list(self.observers),
            "finalists": self.finalists,
            "time_budget": self.time_budget,
        }


def design_from_mapping(data: Mapping[str, Any], registered: tuple[str, ...]) -> DesignRequirements:
    """Build :class:`DesignRequirements` from a parsed ``[design]`` table.

    Parameters
    ----------
    data : mapping
        The table; keys it leaves out take their defaults (:data:`TOML_EXAMPLE`).
    registered : tuple of str
        The registered observers' names (``observers`` must be among them).

    Returns
    -------
    DesignRequirements

    Raises
    ------
    InputError
        An unknown key or a value that breaks its rule (one line naming both).

    Examples
    --------
    >>> r = design_from_mapping({"sample_rate": 500}, ("proposed", "chen"))
    >>> r.digital.sample_rate, r.digital.delay, r.radius_margin
    (500.0, 1, 0.5)
    >>> design_from_mapping({"radius_margin": 1.5}, ("proposed",))
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: design.radius_margin must be in (0, 1], got 1.5
    """
    if not isinstance(data, Mapping):
        raise InputError.rule("design", "be a table", data)
    unknown = sorted(set(data) - KEYS)
    if unknown:
        raise unknown_key(f"design.{unknown[0]}", unknown[0], {k: None for k in sorted(KEYS)})
    digital = digital_from_mapping(
        {"delay": 1, "method": "tustin"}
        | {k: v for k, v in data.items() if k in DIGITAL_DEFAULTS},
        "design",
    )
    margin = parse_value("design.radius_margin", data.get("radius_margin", _OWN["radius_margin"]))
    if not 0 < margin <= 1:
        raise InputError.rule("design.radius_margin", "be in (0, 1]", margin)
    scale = parse_value("design.inertia_scale", data.get("inertia_scale", _OWN["inertia_scale"]))
    if not (math.isfinite(scale) and 0 <= scale <= 4):
        raise InputError.rule("design.inertia_scale", "be in [0, 4]", scale)
    band = parse_value("design.mismatch_band", data.get("mismatch_band", _OWN["mismatch_band"]))
    if not 0 <= band <= 0.5:
        raise InputError.rule("design.mismatch_band", "be in [0, 0.5] (a band +-m)", band)
    count = parse_integer(
        "design.configurations", data.get("configurations", _OWN["configurations"])
    )
    if not 1 <= count <= MAX_CONFIGURATIONS:
        raise InputError.rule("design.configurations", f"be in 1..{MAX_CONFIGURATIONS}", count)
    names = data.get("observers", [])
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise InputError.rule("design.observers", "be an array of observer names", names)
    for name in names:
        if name not in registered:
            raise InputError.rule("design.observers", f"name registered observers {registered}",
                                  name)  # fmt: skip
    if len(set(names)) != len(names):
        raise InputError.rule("design.observers", "name each observer once", names)
    finalists = parse_integer("design.finalists", data.get("finalists", _OWN["finalists"]))
    if not 1 <= finalists <= 10:
        raise InputError.rule("design.finalists", "be in 1..10", finalists)
    budget = parse_value("design.time_budget", data.get("time_budget", _OWN["time_budget"]))
    if not 0 < budget <= MAX_TIME_BUDGET:
        raise InputError.rule("design.time_budget", f"be in (0, {MAX_TIME_BUDGET:g}] s", budget)
    return DesignRequirements(digital, margin, scale, band, count, tuple(names), finalists, budget)
