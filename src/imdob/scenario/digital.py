"""The ``[digital]`` scenario table: how the controller is implemented on a computer.

Absent, the controller runs in continuous time with exact ``q`` and ``q'`` (the paper's
setting). Present, the controller samples its sensors every ``sample_period`` seconds, computes
the torque with difference equations and holds it (zero-order hold); see
:mod:`imdob.digital`. Every key is optional; :data:`TOML_EXAMPLE` lists them with their
defaults and :class:`DigitalSettings` says what each means. Only the validation lives here
(no NumPy); the discretizations themselves are in :mod:`imdob.digital.methods`.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any

from imdob._registry import Registry
from imdob.errors import InputError, format_value, unknown_key
from imdob.scenario.expressions import parse_integer, parse_value

_METHODS = {
    "zoh": "zero-order-hold equivalent: exact for inputs held over a sample (default)",
    "tustin": "bilinear (trapezoidal) transform",
    "euler": "forward Euler, as often coded by hand",
}
_VELOCITY_SOURCES = {
    "exact": "the true q' sampled (plus velocity_noise)",
    "difference": "backward difference of the measured (quantized, noisy) q",
}
#: The discretizations of the controller's continuous dynamics, with one line each.
METHODS: Registry[str] = Registry("digital.method", _METHODS, _METHODS)
#: Where the controller's ``q'`` comes from.
VELOCITY_SOURCES: Registry[str] = Registry("digital.velocity", _VELOCITY_SOURCES, _VELOCITY_SOURCES)
#: Every key of ``[digital]`` with its default, as a scenario file writes them.
TOML_EXAMPLE = """\
[digital]
sample_rate = 1000.0          # Hz; or sample_period = 0.001 [s] (not both)
method = "zoh"                # discretization: "zoh" | "tustin" | "euler"
delay = 0                     # computation delay in samples: 0 | 1
encoder_resolution = 0.0      # rad per count; 0 = exact angles
velocity = "exact"            # "exact" | "difference" (backward difference of measured q)
velocity_cutoff = 0.0         # Hz, first-order low-pass on the measured velocity; 0 = none
angle_noise = 0.0             # rad, standard deviation of white noise added to q
velocity_noise = 0.0          # rad/s, the same on q' (velocity = "exact" only)
noise_seed = 0                # seed of the noise generator
torque_limits = []            # N m per joint; empty = no saturation
frequency_mismatch = []       # true frequency = model frequency * (1 + m): one m for all,
                              # or one per controller frequency; empty = none
"""
#: Sample rate when the scenario has no ``[digital]`` table but a digital study is asked for.
DEFAULT_SAMPLE_RATE = 1000.0
#: The keys of ``[digital]`` with their defaults (``sample_rate`` and ``sample_period`` exclude
#: each other).
DEFAULTS: dict[str, Any] = tomllib.loads(TOML_EXAMPLE)["digital"] | {
    "sample_period": 1.0 / DEFAULT_SAMPLE_RATE
}


@dataclass(frozen=True)
class DigitalSettings:
    """How the controller is implemented digitally (the ``[digital]`` table, validated).

    Parameters
    ----------
    sample_period : float
        ``Ts`` [s], finite and ``> 0``.
    method : {"zoh", "tustin", "euler"}
        Discretization of the controller's continuous dynamics (:data:`METHODS`).
    delay : {0, 1}
        Computation delay in samples: the torque computed from the samples at ``t_k`` acts
        from ``t_k`` (0) or from ``t_k+1`` (1).
    encoder_resolution : float
        Angle quantum [rad]; ``0`` measures ``q`` exactly.
    velocity : {"exact", "difference"}
        Source of the measured ``q'`` (:data:`VELOCITY_SOURCES`).
    velocity_cutoff : float
        Cut-off [Hz] of a first-order low-pass on the measured ``q'``; ``0`` for none.
    angle_noise, velocity_noise : float
        Standard deviations of white Gaussian noise on ``q`` [rad] and ``q'`` [rad/s]
        (``velocity_noise`` only with ``velocity = "exact"``).
    noise_seed : int
        Seed of :func:`numpy.random.default_rng`, ``>= 0``.
    torque_limits : tuple of float or None
        ``|tau_i| <= torque_limits[i]`` [N m], each ``> 0``; ``None`` for no saturation.
    frequency_mismatch : tuple of float
        Relative mismatch of the true disturbance frequencies: a sinusoid of the disturbance at
        the controller's frequency ``w_k`` runs at ``w_k (1 + m_k)``. One value for every
        frequency, one per frequency, or empty (none); each ``> -1``.

    Examples
    --------
    >>> s = DigitalSettings(sample_period=1e-3, method="tustin")
    >>> s.sample_rate, s.exact_sensors
    (1000.0, True)
    >>> DigitalSettings(delay=2)
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: digital.delay must be 0 or 1 (samples), got 2
    """

    sample_period: float = 1.0 / DEFAULT_SAMPLE_RATE
    method: str = "zoh"
    delay: int = 0
    encoder_resolution: float = 0.0
    velocity: str = "exact"
    velocity_cutoff: float = 0.0
    angle_noise: float = 0.0
    velocity_noise: float = 0.0
    noise_seed: int = 0
    torque_limits: tuple[float, ...] | None = None
    frequency_mismatch: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        _validate(asdict(self), "digital")

    @property
    def sample_rate(self) -> float:
        """``1 / sample_period`` [Hz]."""
        return 1.0 / self.sample_period

    @property
    def exact_sensors(self) -> bool:
        """Whether ``q`` and ``q'`` are measured exactly (no quantum, no noise, no filter)."""
        return (
            self.encoder_resolution == 0.0
            and self.velocity == "exact"
            and self.velocity_cutoff == 0.0
            and self.angle_noise == 0.0
            and self.velocity_noise == 0.0
        )

    def validate_for(
        self, n: int, t_final: float, n_frequencies: int, key_path: str = "digital"
    ) -> DigitalSettings:
        """Check the settings against a scenario: ``n`` joints, its horizon and frequencies.

        Parameters
        ----------
        n : int
            Number of joints (length of ``torque_limits``).
        t_final : float
            Horizon [s]; the sample period must not exceed it.
        n_frequencies : int
            Number of controller frequencies (length of a per-frequency ``frequency_mismatch``).
        key_path : str
            How errors name the keys (:func:`key_name`).

        Returns
        -------
        DigitalSettings
            ``self``.

        Raises
        ------
        InputError
            One line naming the key, the value and the rule.
        """
        if self.torque_limits is not None and len(self.torque_limits) != n:
            raise InputError.rule(
                key_name(key_path, "torque_limits"),
                f"have one limit per joint ({n})",
                self.torque_limits,
            )
        if self.sample_period > t_final:
            raise InputError.rule(
                key_name(key_path, "sample_period"),
                f"be at most the horizon simulation.t_final = {t_final:g} s",
                self.sample_period,
            )
        if len(self.frequency_mismatch) not in (0, 1, n_frequencies):
            raise InputError.rule(
                key_name(key_path, "frequency_mismatch"),
                f"have one value or one per controller frequency ({n_frequencies})",
                self.frequency_mismatch,
            )
        return self

    def mismatch_factors(self, n_frequencies: int) -> tuple[float, ...]:
        """``(1 + m_k)`` per controller frequency (all 1 without a mismatch)."""
        m = self.frequency_mismatch or (0.0,)
        values = m * n_frequencies if len(m) == 1 else m
        return tuple(1.0 + v for v in values)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: every field, ``sample_rate`` too, and ``[]`` for no torque limits."""
        out = asdict(self)
        out["sample_rate"] = self.sample_rate
        out["torque_limits"] = list(self.torque_limits or ())
        out["frequency_mismatch"] = list(self.frequency_mismatch)
        return out


def digital_from_mapping(data: Mapping[str, Any], key_path: str = "digital") -> DigitalSettings:
    """Build :class:`DigitalSettings` from a parsed ``[digital]`` TOML table.

    Parameters
    ----------
    data : mapping
        The table; keys it leaves out take :data:`DEFAULTS`. Numbers may be arithmetic text
        (``"1/2000"``).
    key_path : str
        Where the table is, for error messages (``digital.sample_rate must be > 0, got -1.0``);
        ``"--"`` names the keys as command-line options (``--sample-rate``).

    Returns
    -------
    DigitalSettings

    Raises
    ------
    InputError
        Not a table, an unknown key, both ``sample_rate`` and ``sample_period``, a wrong type
        or a value that breaks a rule.

    Examples
    --------
    >>> digital_from_mapping({"sample_rate": "20e3", "torque_limits": [50, 20]}).sample_period
    5e-05
    >>> digital_from_mapping({"sample_rate": 0})
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: digital.sample_rate must be finite and > 0 (Hz), got 0.0
    """
    if not isinstance(data, Mapping):
        raise InputError.rule(key_path, "be a table", data)
    unknown = sorted(set(data) - set(DEFAULTS))
    if unknown:
        raise unknown_key(f"{key_path}.{unknown[0]}", unknown[0], DEFAULTS)
    if "sample_rate" in data and "sample_period" in data:
        raise InputError.rule(
            key_name(key_path, "sample_period"), "not be given together with sample_rate", data
        )
    values: dict[str, Any] = {}
    if "sample_rate" in data:
        rate = parse_value(key_name(key_path, "sample_rate"), data["sample_rate"])
        if not (math.isfinite(rate) and rate > 0):
            raise InputError.rule(key_name(key_path, "sample_rate"), "be finite and > 0 (Hz)", rate)
        values["sample_period"] = 1.0 / rate
    elif "sample_period" in data:
        values["sample_period"] = parse_value(
            key_name(key_path, "sample_period"), data["sample_period"]
        )
    for key in ("encoder_resolution", "velocity_cutoff", "angle_noise", "velocity_noise"):
        if key in data:
            values[key] = parse_value(key_name(key_path, key), data[key])
    for key in ("method", "velocity"):
        if key in data:
            values[key] = data[key]
    for key in ("delay", "noise_seed"):
        if key in data:
            values[key] = parse_integer(key_name(key_path, key), data[key])
    if "torque_limits" in data:
        limits = _numbers(data["torque_limits"], key_name(key_path, "torque_limits"))
        values["torque_limits"] = tuple(limits) if limits else None
    if "frequency_mismatch" in data:
        value = data["frequency_mismatch"]
        key = key_name(key_path, "frequency_mismatch")
        values["frequency_mismatch"] = (
            tuple(_numbers(value, key)) if isinstance(value, list) else (parse_value(key, value),)
        )
    _validate({**_FIELD_DEFAULTS, **values}, key_path)
    return DigitalSettings(**values)


_FIELD_DEFAULTS: dict[str, Any] = {f.name: f.default for f in fields(DigitalSettings)}


def key_name(key_path: str, key: str) -> str:
    """How an error names a key: ``digital.sample_rate``, or ``--sample-rate`` for ``"--"``.

    Examples
    --------
    >>> key_name("digital", "torque_limits"), key_name("--", "torque_limits")
    ('digital.torque_limits', '--torque-limits')
    """
    return "--" + key.replace("_", "-") if key_path == "--" else f"{key_path}.{key}"


def _validate(values: Mapping[str, Any], prefix: str) -> None:
    """Check every field of :class:`DigitalSettings`; errors name ``key_name(prefix, field)``."""
    period = values["sample_period"]
    if not (_is_real(period) and math.isfinite(period) and period > 0):
        raise InputError.rule(key_name(prefix, "sample_period"), "be finite and > 0 (s)", period)
    METHODS.check(values["method"], key_name(prefix, "method"))
    VELOCITY_SOURCES.check(values["velocity"], key_name(prefix, "velocity"))
    if values["delay"] not in (0, 1) or isinstance(values["delay"], bool):
        raise InputError.rule(key_name(prefix, "delay"), "be 0 or 1 (samples)", values["delay"])
    for key in ("encoder_resolution", "velocity_cutoff", "angle_noise", "velocity_noise"):
        v = values[key]
        if not (_is_real(v) and math.isfinite(v) and v >= 0):
            raise InputError.rule(key_name(prefix, key), "be finite and >= 0", v)
    if values["velocity_noise"] > 0 and values["velocity"] != "exact":
        raise InputError.rule(
            key_name(prefix, "velocity_noise"),
            "be 0 unless velocity = 'exact' (a difference inherits angle_noise)",
            values["velocity_noise"],
        )
    seed = values["noise_seed"]
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError.rule(key_name(prefix, "noise_seed"), "be an integer >= 0", seed)
    limits = values["torque_limits"]
    if limits is not None and not (
        len(limits) > 0 and all(_is_real(v) and math.isfinite(v) and v > 0 for v in limits)
    ):
        raise InputError.rule(
            key_name(prefix, "torque_limits"), "be finite limits > 0 [N m], one per joint", limits
        )
    mismatch = values["frequency_mismatch"]
    if not all(_is_real(v) and math.isfinite(v) and v > -1 for v in mismatch):
        raise InputError.rule(
            key_name(prefix, "frequency_mismatch"),
            "contain finite relative mismatches > -1",
            mismatch,
        )


def _is_real(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _numbers(value: Any, key: str) -> list[float]:
    if not isinstance(value, Sequence) or isinstance(value, str):
        raise InputError(f"{key} must be an array of numbers, got {format_value(value)}")
    return [parse_value(f"{key}[{i}]", v) for i, v in enumerate(value)]
