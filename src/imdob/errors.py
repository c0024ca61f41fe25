"""Errors that imdob reports to its users.

:class:`InputError` is bad input (the command line turns it into one line on stderr and
exit code 2); :class:`SimulationError` is a solver that failed or a closed loop that
diverged (always with the time it happened); :class:`ReportError` is a report stage that
failed (named). The last two exit with code 1.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable


class InputError(ValueError):
    """Bad user input. The message is one line naming the parameter, the value and the rule.

    Examples
    --------
    >>> raise InputError.rule("sigma", "be in (0, 1)", 1.5)
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: sigma must be in (0, 1), got 1.5
    """

    @classmethod
    def rule(cls, name: str, rule: str, value: object) -> InputError:
        """Build the standard message ``"<name> must <rule>, got <value>"``."""
        return cls(f"{name} must {rule}, got {format_value(value)}")


class SimulationError(RuntimeError):
    """The integrator failed or the closed loop diverged at time ``t``.

    Parameters
    ----------
    t : float
        Simulation time [s] at which the failure was detected.
    reason : str
        What happened (solver message, or which quantity became non-finite or too large).
    """

    def __init__(self, t: float, reason: str) -> None:
        self.t = float(t)
        self.reason = reason
        super().__init__(f"simulation failed at t = {self.t:.6g} s: {reason}")


class ReportError(RuntimeError):
    """A report stage failed; the previous report (if any) is left untouched."""

    def __init__(self, stage: str, reason: str) -> None:
        self.stage = stage
        super().__init__(f"report stage {stage!r} failed: {reason}")


def format_value(value: object) -> str:
    """Short, unambiguous rendering of a value for an error message."""
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, float):  # also NumPy floats, whose repr is "np.float64(...)"
        return repr(float(value))
    if isinstance(value, complex):
        return f"{value.real:g}{value.imag:+g}j"
    if isinstance(value, Iterable):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    return str(value)


def require_open_interval(name: str, value: float, low: float, high: float) -> float:
    """Return ``value`` as float if ``low < value < high``, else raise :class:`InputError`."""
    v = require_finite(name, value)
    if not low < v < high:
        raise InputError.rule(name, f"be in ({low:g}, {high:g})", value)
    return v


def require_positive(name: str, value: float) -> float:
    """Return ``value`` as float if it is finite and ``> 0``, else raise :class:`InputError`."""
    v = require_finite(name, value)
    if not v > 0:
        raise InputError.rule(name, "be > 0", value)
    return v


def require_nonnegative(name: str, value: float) -> float:
    """Return ``value`` as float if it is finite and ``>= 0``, else raise :class:`InputError`."""
    v = require_finite(name, value)
    if not v >= 0:
        raise InputError.rule(name, "be >= 0", value)
    return v


def require_finite(name: str, value: object) -> float:
    """Return ``value`` as a finite float, else raise :class:`InputError`."""
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError.rule(name, "be a finite real number", value) from None
    if not math.isfinite(v):
        raise InputError.rule(name, "be a finite real number", value)
    return v


def unknown_key(path: str, key: str, known: Iterable[str]) -> InputError:
    """The one-line error for an unknown scenario key ``key`` at ``path``: the known keys and
    the closest of them (:func:`difflib.get_close_matches`, as campaign files do).

    Examples
    --------
    >>> print(unknown_key("controller.sigm", "sigm", ["mu", "sigma"]))
    unknown scenario key 'controller.sigm' (known keys here: mu, sigma; closest: 'sigma')
    """
    names = sorted(str(k) for k in known)
    close = difflib.get_close_matches(str(key), names, n=1, cutoff=0.0)
    hint = f"; closest: {close[0]!r}" if close else ""
    return InputError(f"unknown scenario key {path!r} (known keys here: {', '.join(names)}{hint})")
