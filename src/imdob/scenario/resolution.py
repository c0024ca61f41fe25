"""What a run over time can resolve: the one grid and horizon rule of every time integration.

Every path that integrates a scenario over time applies these rules before any work (one line,
exit code 2): the closed-loop simulation (:func:`imdob.simulation.simulate.simulate`), the
linearised loop's time response (:func:`imdob.loop.time_response.linear_time_response`,
``imdob loop --time-domain``), the sampled-data run
(:func:`imdob.digital.simulate.simulate_digital`) and the report, which checks them all for its
sections up front.

* Steps per period: a uniform grid of step ``h`` resolves a frequency ``w`` when it gives at
  least :data:`MIN_SAMPLES_PER_PERIOD` steps per period, ``w h <= 2 pi / 8``
  (:func:`steps_needed`). The output grid of a continuous run must do so for every frequency of
  the reference and the disturbance and for the outer loop's fastest mode (else the metrics, a
  max and an rms over samples, would not be of the signal: ``t_final = 100``, ``samples = 101``
  gave an rms of 0.012 rad for the linear loop against 1.1e-6 on a fine grid); the Runge-Kutta
  steps of a sampled-data run for every frequency of the torque and reference they integrate.
* Periods on the horizon: at most :data:`MAX_PERIODS` periods of the fastest frequency an
  integrator has to follow (:func:`check_periods`): the observer's own states
  (:meth:`~imdob.observer.base.Observer.horizon_frequency`, the internal-model frequencies) for
  a continuous run, the disturbance and reference for a sampled-data run. A frequency of 1e6
  rad/s on a 10 s horizon is refused, not integrated for hours.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from imdob.errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    from imdob.observer import Observer
    from imdob.scenario.model import Scenario, Signal

#: Steps per period a uniform grid must give every frequency it has to resolve.
MIN_SAMPLES_PER_PERIOD = 8
#: Periods of the fastest frequency an integrator follows that the horizon may hold.
MAX_PERIODS = 100_000

#: ``(w [rad/s], its scenario key or what it is)``: a frequency a grid must resolve.
Source = tuple[float, str]


def signal_frequencies(reference: Sequence[Signal], disturbance: Sequence[Signal]) -> list[Source]:
    """Every frequency of the reference and of the disturbance, each with its scenario key.

    Parameters
    ----------
    reference, disturbance : sequence of Signal
        Per joint (a sampled-data run passes its true, mismatched disturbance).

    Returns
    -------
    list of (float, str)
        ``(w, "disturbance[0].sinusoids[2].frequency")`` for each sinusoid of non-zero
        amplitude (a constant needs no resolution).

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> paper = load_scenario()
    >>> max(signal_frequencies(paper.reference, paper.disturbance))
    (5.0, 'disturbance[1].sinusoids[2].frequency')
    """
    return [
        (x.frequency, f"{key}[{j}].sinusoids[{i}].frequency")
        for key, signals in (("reference", reference), ("disturbance", disturbance))
        for j, signal in enumerate(signals)
        for i, x in enumerate(signal.sinusoids)
        if x.amplitude != 0.0
    ]


def steps_needed(w: float, span: float) -> int:
    """The fewest uniform steps on an interval of length ``span`` that resolve ``w``.

    Parameters
    ----------
    w : float
        Angular frequency [rad/s].
    span : float
        Interval [s].

    Returns
    -------
    int
        At least 1; ``w span / steps <= 2 pi / 8`` (to one part in 1e12).

    Examples
    --------
    >>> steps_needed(45**0.5, 10.0)  # the paper's outer mode on [0, 10] s: 85.4 intervals
    86
    """
    exact = w * span * MIN_SAMPLES_PER_PERIOD / (2 * math.pi)
    return max(1, math.ceil(exact * (1 - 1e-12)))


def check_periods(name: str, w: float, horizon: float, follows: str) -> None:
    """Refuse a horizon that holds more than :data:`MAX_PERIODS` periods of ``w``.

    Parameters
    ----------
    name : str
        The parameter named in the message (the one whose value is ``w``).
    w : float
        The fastest frequency the integrator follows [rad/s].
    horizon : float
        [s].
    follows : str
        Which integrator follows each period, for the message.

    Raises
    ------
    InputError
        One line naming ``name``, ``w`` and the rule.
    """
    periods = w * horizon / (2 * math.pi)
    if periods > MAX_PERIODS:
        raise InputError.rule(
            name,
            f"hold at most {MAX_PERIODS} periods of the fastest frequency on the horizon "
            f"(max w * t_final / (2 pi) <= {MAX_PERIODS}: {follows} follows each period; "
            f"{periods:.3g} periods on [0, {horizon:g}] s)",
            w,
        )


def check_resolution(scenario: Scenario, observer: Observer | None) -> None:
    """Refuse a continuous run (closed loop or linearised) that its grid or horizon cannot
    resolve.

    The output grid gives at least :data:`MIN_SAMPLES_PER_PERIOD` samples per period of every
    reference and disturbance frequency and of the outer loop's fastest mode ``max |s|``,
    ``s^2 + kd s + kp = 0``; for an observer whose own states oscillate
    (:meth:`~imdob.observer.base.Observer.horizon_frequency`), the horizon holds at most
    :data:`MAX_PERIODS` periods of the fastest (module docstring).

    Parameters
    ----------
    scenario : Scenario
        Grid, signals and gains.
    observer : Observer or None
        The observer of the run (``None`` for computed torque).

    Raises
    ------
    InputError
        One line naming the parameter, its value and the rule.

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> check_resolution(load_scenario().replace(samples=20), None)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: simulation.samples must give 8 samples per period ... got 20
    """
    outer = float(np.max(np.abs(np.roots([1.0, scenario.kd, scenario.kp]))))
    sources = [(outer, "the outer loop's fastest mode")]
    sources += signal_frequencies(scenario.reference, scenario.disturbance)
    w, source = max(sources, key=lambda found: found[0])  # the first of the fastest
    needed = steps_needed(w, scenario.t_final)
    if scenario.samples - 1 < needed:
        raise InputError.rule(
            "simulation.samples",
            f"give {MIN_SAMPLES_PER_PERIOD} samples per period of the fastest frequency of the "
            f"run (w dt <= 2 pi / {MIN_SAMPLES_PER_PERIOD}: w = {w:.4g} rad/s ({source}), needs "
            f"samples >= {needed + 1} on [0, {scenario.t_final:g}] s)",
            scenario.samples,
        )
    if observer is not None and (w_model := observer.horizon_frequency()) is not None:
        check_periods(
            f"observer.{observer.table}.frequencies", w_model, scenario.t_final, "the integrator"
        )


__all__ = [
    "MAX_PERIODS",
    "MIN_SAMPLES_PER_PERIOD",
    "check_periods",
    "check_resolution",
    "signal_frequencies",
    "steps_needed",
]
