"""Sampled-data simulation: the digital controller on the full nonlinear arm (any serial arm).

At ``t_k = k Ts`` (``k = 0 .. floor(t_final / Ts)``) the controller of
:mod:`imdob.digital.controller` reads the sensors and computes ``tau_k`` with its difference
equations; the torque it commands is held until the next sample (zero-order hold, after the
saturation and the computation delay). Between samples the arm (``M(q) q'' + N(q, q') = u +
tau_d(t)``, the scenario's actual arm, ``tau_d`` with its true -- possibly mismatched --
frequencies) is integrated with the classical 4th-order Runge-Kutta method, ``substeps`` steps
per sample (default: steps of at most :data:`MAX_STEP`, and 8 per period of the fastest
frequency of the reference and the true disturbance). A run whose steps cannot resolve those
frequencies -- more than 100 000 periods on the horizon, or too few ``substeps`` given -- is
refused before any work (:func:`check_sampled_data`, the rule of every time integration,
:mod:`imdob.scenario.resolution`). The torque is constant over a sample,
so the arm's right-hand side is smooth there and RK4 converges at 4th order: at 1 kHz with one
step per sample, a sample's step is within about 1e-15 rad of a DOP853 integration with
``rtol = 1e-12`` (:func:`plant_integration_error`; ``analysis/benchmark.py``, section
``digital``, also compares whole runs with 16 steps per sample).

Sensors (:class:`~imdob.scenario.digital.DigitalSettings`): ``q`` plus white noise, quantized to
the encoder resolution (rounded to the nearest count); ``q'`` exact (plus its own noise) or the
backward difference of the measured ``q`` (the arm assumed to have moved at ``q'(0)`` before
``t = 0``), optionally low-passed. The noise is drawn up front from
``numpy.random.default_rng(noise_seed)``, an ``(n, K)`` array per noise.

Two paths share the sample loop (:func:`_run`: sensors, law, delay, divergence check) and
differ in the arithmetic per sample:

* ``generic`` -- any :class:`~imdob.plant.base.Manipulator` (a URDF arm on Pinocchio) and any
  controller: the law is :func:`~imdob.digital.controller.computed_torque` or the observer's
  :meth:`~imdob.observer.base.Observer.digital_law` on ``(n,)`` arrays, the RK4 steps call the
  arm's forward dynamics (``aba``). Measured 120-220 us per sample for the 6-joint UR5 on the
  shared 2-core machine (four ``aba`` calls, ``M-bar``, an ``eigh`` and some 40 NumPy
  operations on 6-vectors), so 10 s at 1 kHz take 1-2 s.
* ``two-link floats`` -- an optional fast path registered per (arm class, controller) in
  :data:`FAST_LAWS` (:func:`register_fast_law`); today the paper's
  :class:`~imdob.plant.two_link.TwoLinkArm` with ``ct``, ``proposed``, ``chen``, ``dob`` and
  ``eso``: the same equations written on Python floats (``M``, ``M^-1``, ``N`` and the 2 x 2
  low-passes in closed form; NumPy only for the ``2 x nu`` internal-model update and the
  acceleration observers' chains), about 10-15 us per sample, 10 to 25 times less than the
  generic path on this arm (whose NumPy forward dynamics cost 30 us a call); 10 s at 1 kHz
  of the DOB or the ESO take 0.27 s, 8 times less than the generic path
  (``analysis/benchmark.py``, section ``digital``). Each agrees with the generic path to
  round-off (tested: 5e-15 rad); a controller without one runs the generic path on this arm
  too.

The actual arm of the scenario (:meth:`~imdob.scenario.model.Scenario.arm`) carries its joint
friction (``[plant.actual.friction]``, on the generic path). An actuator lag
(``[plant.actual.actuator]``, :class:`~imdob.plant.friction.ActuatorLag`) is solved exactly
between samples: under the held command ``u_k`` the applied torque is ``u_k + (a_k - u_k)
exp(-(t - t_k) / T_a)``, evaluated at every Runge-Kutta stage, and ``a_k+1`` is its value at
``t_k+1`` (the zero-order-hold form :meth:`~imdob.plant.friction.ActuatorLag.discrete`); ``a_0``
is the first command (generic path). The default ``substeps`` also keeps the steps at most the
shortest ``T_a``: a stage sees the torque at its time, so a jump ``a_k -> u_k`` much faster than
a step would be sampled, not integrated (at ``h <= T_a`` RK4 integrates ``exp(-s / T_a)`` to
``(h / T_a)^4 / 2880 < 4e-4`` of the transient).

With ``[plant.actual] engine = "mujoco"`` the arm is stepped by MuJoCo
(:class:`~imdob.plant.mujoco_arm.MujocoArm`, integrator ``implicitfast``) in ``substeps`` steps
per sample, at least :data:`~imdob.plant.mujoco_arm.MIN_SUBSTEPS` (a time step of at most a
tenth of the sample period), each under the torque (held command, lag, disturbance) at its
start; :attr:`DigitalRun.engine` states the engine, integrator and step.

A run whose errors or commanded torque leave their bounds
(:class:`~imdob.simulation.closed_loop.RunLimits`; the torque bound is 100 times the largest
torque the task needs, :func:`task_torque`) is stopped and returned as ``diverged`` with the
time and the quantity (never raised; a NaN fails every bound).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from operator import add, sub
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from imdob._display import Display
from imdob.digital import figures
from imdob.digital.controller import (
    CT,
    Controller,
    check_controller,
    computed_torque,
    controller_name,
    digital_context,
    resolve_observer,
)
from imdob.digital.methods import DISCRETIZATIONS
from imdob.errors import InputError
from imdob.export.runtime import held_torque
from imdob.observer import ChenObserver, InternalModelObserver, Observer
from imdob.observer.base import DigitalContext, Law, Vector
from imdob.observer.dob import AccelerationObserver, ClassicalDOB
from imdob.observer.eso import ExtendedStateObserver
from imdob.observer.internal_model import internal_model_recursion
from imdob.observer.saturation import solve_saturated
from imdob.plant.base import Manipulator
from imdob.plant.friction import ActuatorLag
from imdob.plant.mujoco_arm import MIN_SUBSTEPS, MujocoArm
from imdob.plant.two_link import TwoLinkArm
from imdob.scenario.digital import DigitalSettings
from imdob.scenario.model import MAX_SAMPLES, Scenario, Signal, Sinusoid, signals_at
from imdob.scenario.resolution import (
    MIN_SAMPLES_PER_PERIOD,
    check_periods,
    signal_frequencies,
    steps_needed,
)
from imdob.simulation.closed_loop import RunLimits
from imdob.simulation.metrics import (
    DIVERGED,
    FINISHED,
    RunStatus,
    TrackingMetrics,
    tracking_metrics,
)

#: Largest Runge-Kutta step between samples [s] (the default number of substeps follows).
MAX_STEP = 1e-3
#: Default divergence bound on the commanded torque, in units of :func:`task_torque`.
DIVERGENCE_FACTOR = 100.0


#: Keys of :meth:`DigitalRun.to_dict` from before observers were plug-ins, kept for its
#: readers: ``key -> (observer name, parameter of its table)``, ``None`` for other controllers.
LEGACY_KEYS: dict[str, tuple[str, str]] = {"sigma": ("proposed", "sigma"), "chen_c": ("chen", "c")}


@dataclass(frozen=True, repr=False)
class DigitalRun(RunStatus):
    """One sampled-data run. Arrays are ``(n, K)`` (joint, sample) on ``t_k = k Ts``.

    Attributes
    ----------
    controller : str
        ``"ct"`` or the observer's name.
    settings : DigitalSettings
    observer : Observer or None
        The observer that ran (its parameters); ``None`` for computed torque.
    t : ndarray, shape (K,)
    q, dq, qd, e : ndarray
        True angles and rates at the samples, reference, ``e = qd - q``.
    tau, u : ndarray
        Torque computed at ``t_k`` and torque applied over ``[t_k, t_k+1)`` (saturated,
        delayed).
    tau_d : ndarray
        The true disturbance at the samples.
    status : int
        A key of :data:`~imdob.simulation.metrics.STATUSES`, as for a continuous run: 0
        finished, -2 diverged.
    message : str
        ``finished``, or when and what left its bound.
    t_failure : float or None
    substeps : int
        Runge-Kutta steps per sample.
    wall_seconds : float
    joint_names : tuple of str
        The arm's, for tables and figures.
    path : {"generic", "two-link floats", "generic law, two-link float plant"}
        Which arithmetic ran (module docstring): an observer without a float law on the
        2-link arm still has the arm stepped on floats.
    engine : str or None
        What stepped the arm when it was not imdob's RK4: MuJoCo's version, integrator and time
        step (:attr:`~imdob.plant.mujoco_arm.MujocoArm.description`).
    """

    controller: str
    settings: DigitalSettings
    observer: Observer | None
    t: np.ndarray = field(repr=False)
    q: np.ndarray = field(repr=False)
    dq: np.ndarray = field(repr=False)
    qd: np.ndarray = field(repr=False)
    e: np.ndarray = field(repr=False)
    tau: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)
    tau_d: np.ndarray = field(repr=False)
    status: int
    message: str
    t_failure: float | None
    substeps: int
    wall_seconds: float
    joint_names: tuple[str, ...] = ()
    path: str = "generic"
    engine: str | None = None

    def metrics(self) -> TrackingMetrics:
        """The tracking metrics of a finished run on its sample grid
        (:func:`~imdob.simulation.metrics.tracking_metrics`, the formula of every run; the
        torque is the one applied, ``u``).

        Raises
        ------
        SimulationError
            The run diverged: it has no metrics.
        """
        self.raise_for_status()
        return tracking_metrics(self.t, self.e, self.u, torque_limits=self.settings.torque_limits)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (no trajectories)."""
        m = self.metrics() if self.success else None
        table = {} if self.observer is None else self.observer.to_table()
        return {
            "controller": self.controller,
            **{
                key: table[parameter] if self.controller == name else None
                for key, (name, parameter) in LEGACY_KEYS.items()
            },
            "observer": None if self.observer is None else self.observer.to_dict(),
            "sample_period": self.settings.sample_period,
            "samples": int(self.t.size),
            "status": self.status,
            "outcome": self.outcome,
            "message": self.message,
            "t_failure": self.t_failure,
            "metrics": None if m is None else m.to_dict(),
            "substeps": self.substeps,
            "path": self.path,
            **({} if self.engine is None else {"engine": self.engine}),
            "wall_seconds": self.wall_seconds,
        }

    #: The ``(n, K)`` arrays of :meth:`to_pandas`: the continuous run's and ``u``, the torque
    #: applied over each sample interval.
    TRAJECTORIES = ("q", "dq", "qd", "e", "tau", "u", "tau_d")

    def _display(self) -> Display:
        sigma = getattr(self.observer, "sigma", None)  # the internal-model observer's
        rate = f"{self.settings.sample_rate:g} Hz, {self.settings.method}"
        if sigma is not None:
            rate += f", sigma = {sigma:g}"
        return f"{self.controller} sampled-data run at {rate}", self._run_rows()

    def plot(self, kind: str = "error", *, ax: Axes | None = None) -> Figure:
        """:func:`imdob.digital.figures.plot_run`: tracking error or applied torque."""
        return figures.plot_run(self, kind, ax=ax)


def true_disturbance(scenario: Scenario, settings: DigitalSettings) -> tuple[Signal, ...]:
    """The scenario's disturbance with each sinusoid at a controller frequency ``w_k`` moved to
    ``w_k (1 + m_k)`` (:attr:`DigitalSettings.frequency_mismatch`); other sinusoids unchanged.

    Parameters
    ----------
    scenario : Scenario
    settings : DigitalSettings

    Returns
    -------
    tuple of Signal
    """
    frequencies = scenario.internal_model_observer().internal_model.disturbance.frequencies
    factors = dict(zip(frequencies, settings.mismatch_factors(len(frequencies)), strict=True))
    return tuple(
        Signal(
            d.offset,
            tuple(
                Sinusoid(s.amplitude, s.frequency * factors.get(s.frequency, 1.0), s.phase)
                for s in d.sinusoids
            ),
        )
        for d in scenario.disturbance
    )


def _sample_count(horizon: float, T: float) -> int:
    """The last sample's index ``k``: ``k Ts <= horizon`` (to one part in 1e12)."""
    return math.floor(horizon / T * (1 + 1e-12))


def check_sampled_data(
    scenario: Scenario, settings: DigitalSettings, horizon: float, substeps: int | None = None
) -> int:
    """Refuse, before any work, a sampled-data run that its samples or Runge-Kutta steps cannot
    resolve; return its steps per sample.

    The rules of every time integration (:mod:`imdob.scenario.resolution`) for the steps that
    integrate the arm: at most ``MAX_SAMPLES`` samples over the horizon; the horizon holds at
    most :data:`~imdob.scenario.resolution.MAX_PERIODS` periods of the fastest frequency of the
    reference and of the true disturbance (:func:`true_disturbance`); the steps ``Ts /
    substeps`` give 8 per period of it. The default ``substeps`` is the fewest that do and that
    keep the steps at most :data:`MAX_STEP`.

    Parameters
    ----------
    scenario : Scenario
    settings : DigitalSettings
        Validated for the scenario and ``horizon`` here.
    horizon : float
        [s].
    substeps : int, optional
        Runge-Kutta steps per sample; default as above.

    Returns
    -------
    int
        The Runge-Kutta steps per sample.

    Raises
    ------
    InputError
        One line naming the parameter, its value and the rule.

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> paper = load_scenario()
    >>> check_sampled_data(paper, DigitalSettings(sample_period=0.01), 10.0)
    10
    >>> spin = Signal(0.0, (Sinusoid(1.0, 1e6),))
    >>> spinning = paper.replace(disturbance=(spin, spin))
    >>> check_sampled_data(spinning, DigitalSettings(), 10.0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: disturbance[0].sinusoids[0].frequency must hold at most 100000 ...
    """
    scenario.check_digital(settings, horizon)
    T = settings.sample_period
    if _sample_count(horizon, T) + 1 > MAX_SAMPLES:
        raise InputError.rule(
            "digital.sample_period",
            f"give at most {MAX_SAMPLES} samples over the horizon of {horizon:g} s",
            T,
        )
    sources = signal_frequencies(scenario.reference, true_disturbance(scenario, settings))
    w, source = max(sources, key=lambda found: found[0], default=(0.0, ""))
    check_periods(source, w, horizon, "the Runge-Kutta integration of the arm")
    needed = steps_needed(w, T)
    if substeps is None:
        return max(needed, math.ceil(T / MAX_STEP * (1 - 1e-12)))
    if not (isinstance(substeps, int) and substeps >= 1):
        raise InputError.rule("substeps", "be an integer >= 1", substeps)
    if substeps < needed:
        raise InputError.rule(
            "substeps",
            f"give {MIN_SAMPLES_PER_PERIOD} Runge-Kutta steps per period of the fastest "
            f"frequency the arm is driven at (w Ts / substeps <= 2 pi / {MIN_SAMPLES_PER_PERIOD}: "
            f"w = {w:.4g} rad/s ({source}), needs substeps >= {needed} at Ts = {T:g} s)",
            substeps,
        )
    return substeps


def simulate_digital(
    scenario: Scenario,
    settings: DigitalSettings | None = None,
    controller: Controller = "proposed",
    *,
    sigma: float | None = None,
    chen_c: float | None = None,
    t_final: float | None = None,
    substeps: int | None = None,
    limits: RunLimits | None = None,
    generic: bool = False,
) -> DigitalRun:
    """Simulate the sampled-data loop of the scenario's arm (module docstring).

    Parameters
    ----------
    scenario : Scenario
        Arm, reference, disturbance, gains, ``sigma``, Chen's ``c``, initial state, horizon.
    settings : DigitalSettings, optional
        Default :class:`DigitalSettings` (1 kHz, ``zoh``, no delay, exact sensors).
    controller : str or Observer
        ``"ct"``, a registered observer's name (the scenario's instance of it) or an observer
        instance (:func:`~imdob.digital.controller.check_controller`).
    sigma, chen_c : float, optional
        Override the scenario's (for the observers taken from it by name).
    t_final : float, optional
        Override the horizon [s].
    substeps : int, optional
        Runge-Kutta steps per sample (default: the fewest that give steps of at most
        :data:`MAX_STEP` and 8 per period of the fastest frequency, :func:`check_sampled_data`,
        and steps of at most the actuator lag's shortest time constant; MuJoCo's steps: at
        least :data:`~imdob.plant.mujoco_arm.MIN_SUBSTEPS`).
    limits : RunLimits, optional
        Divergence bounds. Default: :class:`RunLimits`' angle and rate bounds, and
        :data:`DIVERGENCE_FACTOR` times :func:`task_torque` on the commanded torque (a sampled
        loop past its limit can swing the arm around for seconds with errors of several rad
        and 1e4 N m before any looser bound trips).
    generic : bool
        Run the NumPy path of any arm even where a float path is registered
        (:data:`FAST_LAWS`; to check it against the generic one; about ten times slower).

    Returns
    -------
    DigitalRun

    Raises
    ------
    InputError
        Bad settings for this scenario (limits of the wrong length, a sample period longer
        than the horizon, a mismatch of the wrong length), too many samples, or a reference or
        disturbance its Runge-Kutta steps cannot resolve (:func:`check_sampled_data`).

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> run = simulate_digital(load_scenario(), DigitalSettings(), "proposed", sigma=0.3,
    ...                        t_final=1.0)
    >>> run.status, run.outcome, run.t.size, run.path
    (0, 'finished', 1001, 'two-link floats')
    """
    settings = DigitalSettings() if settings is None else settings
    controller = check_controller(controller)
    if sigma is not None:
        scenario = scenario.replace_observer("proposed", sigma=sigma)
    if chen_c is not None:
        scenario = scenario.replace_observer("chen", c=chen_c)
    horizon = scenario.t_final if t_final is None else float(t_final)
    lag = scenario.actuator
    if substeps is None and lag is not None:  # steps of at most the shortest T_a
        substeps = max(
            check_sampled_data(scenario, settings, horizon),
            math.ceil(settings.sample_period / min(lag.time_constant) * (1 - 1e-12)),
        )
    substeps = check_sampled_data(scenario, settings, horizon, substeps)
    T = settings.sample_period
    mujoco = None
    if scenario.engine == "mujoco":
        substeps = max(substeps, MIN_SUBSTEPS)
        mujoco = scenario.mujoco_arm(T / substeps)
    count = _sample_count(horizon, T)
    observer = resolve_observer(scenario, controller)
    name = controller_name(controller)
    plant, model = scenario.arm("actual"), scenario.arm("nominal")
    two_link = (
        not generic
        and lag is None
        and mujoco is None
        and isinstance(plant, TwoLinkArm)
        and isinstance(model, TwoLinkArm)
    )
    fast = FAST_LAWS.get((TwoLinkArm, name)) if two_link else None
    if limits is None:
        limits = RunLimits(torque=DIVERGENCE_FACTOR * task_torque(scenario))
    start = time.perf_counter()
    t = np.arange(count + 1) * T
    fine = np.arange(2 * substeps * count + 1) * (T / (2 * substeps))
    disturbance = signals_at(true_disturbance(scenario, settings), fine)
    references = np.stack([signals_at(scenario.reference, t, order) for order in (0, 1, 2)])
    context = digital_context(scenario, settings, references, model)
    if fast is not None:
        law = fast(observer, context)
    else:
        law = computed_torque(context) if observer is None else observer.digital_law(context)
    if two_link:  # the 2-link arm's float arithmetic, whichever law drives it
        step = _two_link_step(plant, disturbance, T, substeps)  # type: ignore[arg-type]
        within = _two_link_within(references, limits)
    else:
        applied = _applied_torque(lag, T, substeps, scenario.n)
        if mujoco is None:
            step = _rk4_step(plant, disturbance, T, substeps, applied)
        else:
            step = _mujoco_step(mujoco, disturbance, T, substeps, applied)
        within = _within(references, limits)
    data, status, message, failure = _run(
        scenario, settings, law, step, within, references, count, limits
    )
    q, dq, tau, u = data
    size = q.shape[1]
    qd = references[0, :, :size]
    return DigitalRun(
        controller=name,
        settings=settings,
        observer=observer,
        t=t[:size],
        q=q,
        dq=dq,
        qd=qd,
        e=qd - q,
        tau=tau,
        u=u,
        tau_d=disturbance[:, : 2 * substeps * size : 2 * substeps],
        status=status,
        message=message,
        t_failure=failure,
        substeps=substeps,
        wall_seconds=time.perf_counter() - start,
        joint_names=tuple(plant.joint_names),
        path=_PATHS[(fast is not None, two_link)],
        engine=None if mujoco is None else mujoco.description,
    )


#: ``DigitalRun.path`` by (a float law, the float plant).
_PATHS = {
    (True, True): "two-link floats",
    (False, True): "generic law, two-link float plant",
    (False, False): "generic",
}

#: ``step(k, q_k, q'_k, u_k) -> (q_k+1, q'_k+1)``: the arm over one sample, the torque held.
Step = Callable[[int, Vector, Vector, Vector], tuple[Vector, Vector]]
#: ``within(k, q_k, q'_k, tau_k)``: whether the errors and the torque are inside their bounds.
Within = Callable[[int, Vector, Vector, Vector], bool]


def _run(
    scenario: Scenario,
    settings: DigitalSettings,
    law: Law,
    step: Step,
    within: Within,
    references: np.ndarray,
    count: int,
    limits: RunLimits,
) -> tuple[tuple[np.ndarray, ...], int, str, float | None]:
    """The sample loop of both paths: sensors, law, delay, record, divergence check, step.

    Vectors are tuples of floats on the 2-link path and ``(n,)`` arrays on the generic one.
    """
    T, n = settings.sample_period, scenario.n
    measure = None if settings.exact_sensors else _sensors(settings, n, count)
    q: Vector = tuple(float(x) for x in scenario.q0)
    w: Vector = tuple(float(x) for x in scenario.dq0)
    held: Vector = (0.0,) * n
    delay = settings.delay
    out: list[tuple[float, ...]] = []
    record = out.append
    status, message, failure = FINISHED, "finished", None
    for k in range(count + 1):
        qm, wm = (q, w) if measure is None else measure(k, q, w)
        tau, u = law(k, qm, wm)
        if delay:
            u, held = held, u
        record((*q, *w, *tau, *u))
        if not within(k, q, w, tau):
            status, failure = DIVERGED, k * T
            e, de = references[0, :, k] - q, references[1, :, k] - w
            message = f"diverged at t = {failure:.4g} s: " + _violation(e, de, tau, limits)
            break
        if k == count:
            break
        q, w = step(k, q, w, u)
    rows = np.array(out, dtype=float).T.reshape(4, n, -1)  # q, q', tau, u
    return (rows[0], rows[1], rows[2], rows[3]), status, message, failure


def _within(references: np.ndarray, limits: RunLimits) -> Within:
    """The divergence check of any arm: ``bound > |x|`` per joint (false for NaN)."""
    qds, dqds = (references[i].T.tolist() for i in (0, 1))
    below_e = float(limits.angle_error).__gt__
    below_de = float(limits.rate_error).__gt__
    below_tau = float(limits.torque).__gt__

    def within(k: int, q: Vector, w: Vector, tau: Vector) -> bool:
        return (
            all(map(below_e, map(abs, map(sub, qds[k], q))))
            and all(map(below_de, map(abs, map(sub, dqds[k], w))))
            and all(map(below_tau, map(abs, tau)))
        )

    return within


def _two_link_within(references: np.ndarray, limits: RunLimits) -> Within:
    """:func:`_within` of two joints on floats (a fifth of its time, a sixth of a sample's)."""
    qd1s, qd2s, dqd1s, dqd2s = references[:2].reshape(4, -1).tolist()
    bound_e, bound_de, bound_tau = limits.angle_error, limits.rate_error, limits.torque

    def within(k: int, q: Vector, w: Vector, tau: Vector) -> bool:
        (q1, q2), (w1, w2), (tau1, tau2) = q, w, tau
        return (
            abs(qd1s[k] - q1) < bound_e
            and abs(qd2s[k] - q2) < bound_e
            and abs(dqd1s[k] - w1) < bound_de
            and abs(dqd2s[k] - w2) < bound_de
            and abs(tau1) < bound_tau
            and abs(tau2) < bound_tau
        )

    return within


def _violation(e: Vector, de: Vector, tau: Vector, limits: RunLimits) -> str:
    """What left its bound first: angle error, rate error, torque (lowest joint first)."""
    for label, values, bound, unit in (
        ("|qd{i} - q{i}|", e, limits.angle_error, "rad"),
        ("|qd{i}' - q{i}'|", de, limits.rate_error, "rad/s"),
        ("|tau{i}|", tau, limits.torque, "N m"),
    ):
        for i, v in enumerate(values):
            if not abs(v) < bound:
                return f"{label.format(i=i + 1)} = {abs(v):.3g} {unit} exceeded {bound:.3g}"
    return "within bounds"


#: ``applied(u_k) -> (2 substeps + 1, n)``: the actuator's torque at the half steps of one
#: sample under the held command ``u_k`` (called once per sample, in order).
Applied = Callable[[np.ndarray], np.ndarray]


def _applied_torque(lag: ActuatorLag | None, T: float, substeps: int, n: int) -> Applied:
    """The applied torque over a sample: the command itself, or behind the lag ``u_k + (a_k -
    u_k) exp(-s / T_a)`` at ``s = i T / (2 substeps)``, ``a_0 = u_0``, ``a_k+1`` its last row."""
    points = 2 * substeps + 1
    if lag is None:
        return lambda u: np.broadcast_to(u, (points, n))
    s = np.arange(points) * (T / (2 * substeps))
    decay = np.exp(-np.outer(s, 1.0 / np.asarray(lag.time_constant)))  # (points, n)
    state: list[np.ndarray] = []  # a_k, once the first command is known

    def applied(u: np.ndarray) -> np.ndarray:
        start = state.pop() if state else u
        rows = u + (start - u) * decay
        state.append(rows[-1])
        return rows

    return applied


def _rk4_step(
    arm: Manipulator, disturbance: np.ndarray, T: float, substeps: int, applied: Applied
) -> Step:
    """Classical RK4 on ``(q, q')`` of any arm (its forward dynamics) under the applied torque
    (:func:`_applied_torque`) plus the disturbance at each stage."""
    h = T / substeps
    half, sixth = h / 2, h / 6
    dist = np.ascontiguousarray(disturbance.T)  # (fine, n)
    acc = arm.acceleration

    def step(k: int, q: Vector, w: Vector, u: Vector) -> tuple[np.ndarray, np.ndarray]:
        x, y = (np.asarray(z, dtype=float) for z in (q, w))  # q, q' as arrays
        torque = applied(np.asarray(u, dtype=float))
        j, i = 2 * substeps * k, 0
        for _ in range(substeps):
            a = acc(x, y, torque[i] + dist[j])
            f = torque[i + 1] + dist[j + 1]
            v = y + half * a
            b = acc(x + half * y, v, f)
            p = y + half * b
            c = acc(x + half * v, p, f)
            r = y + h * c
            g = acc(x + h * p, r, torque[i + 2] + dist[j + 2])
            x = x + sixth * (y + 2 * v + 2 * p + r)
            y = y + sixth * (a + 2 * b + 2 * c + g)
            j += 2
            i += 2
        return x, y

    return step


def _mujoco_step(
    arm: MujocoArm, disturbance: np.ndarray, T: float, substeps: int, applied: Applied
) -> Step:
    """``substeps`` MuJoCo steps per sample, each under the applied torque plus the
    disturbance at its start (:meth:`~imdob.plant.mujoco_arm.MujocoArm.step`)."""
    dist = np.ascontiguousarray(disturbance.T)  # (fine, n)
    width = 2 * substeps

    def step(k: int, q: Vector, w: Vector, u: Vector) -> tuple[np.ndarray, np.ndarray]:
        torque = applied(np.asarray(u, dtype=float))[:-1:2] + dist[width * k : width * (k + 1) : 2]
        return arm.step(np.asarray(q, dtype=float), np.asarray(w, dtype=float), torque, T)

    return step


def _two_link_step(arm: TwoLinkArm, disturbance: np.ndarray, T: float, substeps: int) -> Step:
    """:func:`_rk4_step` of the 2-link arm on floats: ``M(q)^-1 (f - N)`` in closed form."""
    h = T / substeps
    half, sixth = h / 2, h / 6
    d1, d3, hh, k1, k2 = arm.d1, arm.d3, arm.h, arm.k1, arm.k2
    cos, sin = math.cos, math.sin
    dist1, dist2 = disturbance[0].tolist(), disturbance[1].tolist()

    def acc(q1: float, q2: float, w1: float, w2: float, f1: float, f2: float):
        """``q'' = M(q)^-1 (f - N(q, q'))`` of the actual arm (``f = u + tau_d``)."""
        c2 = hh * cos(q2)
        hs = hh * sin(q2)
        g2 = k2 * cos(q1 + q2)
        b1 = f1 + hs * (2 * w1 * w2 + w2 * w2) - k1 * cos(q1) - g2
        b2 = f2 - hs * w1 * w1 - g2
        m12 = c2 + d3
        m11 = d1 + c2 + m12
        det = m11 * d3 - m12 * m12
        return (d3 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det

    def step(k: int, q: Vector, w: Vector, u: Vector) -> tuple[Vector, Vector]:
        (q1, q2), (w1, w2), (u1, u2) = q, w, u
        j = 2 * substeps * k
        for _ in range(substeps):
            a1, a2 = acc(q1, q2, w1, w2, u1 + dist1[j], u2 + dist2[j])
            f1, f2 = u1 + dist1[j + 1], u2 + dist2[j + 1]
            v1, v2 = w1 + half * a1, w2 + half * a2
            b1, b2 = acc(q1 + half * w1, q2 + half * w2, v1, v2, f1, f2)
            p1, p2 = w1 + half * b1, w2 + half * b2
            c1, c2 = acc(q1 + half * v1, q2 + half * v2, p1, p2, f1, f2)
            r1, r2 = w1 + h * c1, w2 + h * c2
            g1, g2 = acc(q1 + h * p1, q2 + h * p2, r1, r2, u1 + dist1[j + 2], u2 + dist2[j + 2])
            q1 += sixth * (w1 + 2 * v1 + 2 * p1 + r1)
            q2 += sixth * (w2 + 2 * v2 + 2 * p2 + r2)
            w1 += sixth * (a1 + 2 * b1 + 2 * c1 + g1)
            w2 += sixth * (a2 + 2 * b2 + 2 * c2 + g2)
            j += 2
        return (q1, q2), (w1, w2)

    return step


def _sensors(
    settings: DigitalSettings, n: int, count: int
) -> Callable[[int, Vector, Vector], tuple[Vector, Vector]]:
    """``measure(k, q, q') -> (q, q')`` as the controller sees them, per joint on floats."""
    T = settings.sample_period
    rng = np.random.default_rng(settings.noise_seed)
    shape = (n, count + 1)
    na = nv = None  # per sample, a tuple per joint
    if settings.angle_noise:
        na = (rng.standard_normal(shape) * settings.angle_noise).T.tolist()
    if settings.velocity_noise:
        nv = (rng.standard_normal(shape) * settings.velocity_noise).T.tolist()
    res = settings.encoder_resolution
    difference = settings.velocity == "difference"
    cutoff = settings.velocity_cutoff
    psi = phi = 1.0
    if cutoff > 0:
        psi_m, phi_m = DISCRETIZATIONS[settings.method].lowpass(
            np.array([[2 * math.pi * cutoff * T]])
        )
        psi, phi = float(psi_m[0, 0]), float(phi_m[0, 0])
    memory: dict[str, Vector] = {}  # the last measured q, the velocity filter's state
    floor = math.floor

    def measure(k: int, q: Vector, w: Vector) -> tuple[Vector, Vector]:
        if na is not None:
            q = tuple(map(add, q, na[k]))
        if res:
            q = tuple(res * floor(x / res + 0.5) for x in q)
        if difference:
            if k == 0:  # as if the arm had moved at q'(0) before t = 0
                memory["q"] = tuple(x - T * v for x, v in zip(q, w, strict=True))
            w = tuple((x - p) / T for x, p in zip(q, memory["q"], strict=True))
            memory["q"] = q
        elif nv is not None:
            w = tuple(map(add, w, nv[k]))
        if cutoff > 0:
            state = w if k == 0 else memory["filter"]  # the filter starts at rest
            x = tuple(v + psi * (s - v) for v, s in zip(w, state, strict=True))
            memory["filter"] = tuple(v + phi * (y - v) for v, y in zip(w, x, strict=True))
            w = x
        return q, w

    return measure


#: ``fast(observer, context) -> law``: a controller's law written on floats for one arm class
#: (``observer`` is ``None`` for computed torque); the same difference equations as the generic
#: :meth:`~imdob.observer.base.Observer.digital_law`, to round-off.
FastLaw = Callable[[Observer | None, DigitalContext], Law]
#: The optional float paths of the sample loop, by (arm class, controller name): the arm's
#: Runge-Kutta steps are on floats too (:func:`_two_link_step`). A controller without one runs
#: the generic path (module docstring).
FAST_LAWS: dict[tuple[type[Manipulator], str], FastLaw] = {}


def register_fast_law(arm: type[Manipulator], controller: str) -> Callable[[FastLaw], FastLaw]:
    """Register a float law of ``controller`` (``"ct"`` or an observer's name) on ``arm``
    (a decorator); each needs a test against the generic path.

    Parameters
    ----------
    arm : type
        The arm class (model and plant both of it).
    controller : str

    Returns
    -------
    callable
        The decorator, returning the law unchanged.
    """

    def add(fast: FastLaw) -> FastLaw:
        if (arm, controller) in FAST_LAWS:
            raise InputError.rule("fast law", "be new", f"{arm.__name__}, {controller}")
        FAST_LAWS[(arm, controller)] = fast
        return fast

    return add


def _two_link_outer(
    context: DigitalContext,
) -> tuple[Callable[..., tuple[float, ...]], Callable[..., tuple[float, ...]]]:
    """``outer`` and ``reference_torque`` of the 2-link model on floats (``M-bar``, ``v``,
    ``N-bar`` in closed form)."""
    model: TwoLinkArm = context.model
    refs = context.references.reshape(-1, 6).tolist()  # (qd, qd', qd'') per sample
    d1, d3, hb, k1, k2 = model.d1, model.d3, model.h, model.k1, model.k2
    kp, kd = context.kp, context.kd
    cos, sin = math.cos, math.sin

    def outer(k: int, q1: float, q2: float, w1: float, w2: float):
        """``M-bar(q)`` entries ``m11, m12`` and ``v = qd'' + kp (qd - q) + kd (qd' - q')``."""
        qd1, qd2, dqd1, dqd2, ddqd1, ddqd2 = refs[k]
        m12 = hb * cos(q2) + d3
        v1 = ddqd1 + kp * (qd1 - q1) + kd * (dqd1 - w1)
        v2 = ddqd2 + kp * (qd2 - q2) + kd * (dqd2 - w2)
        return d1 + hb * cos(q2) + m12, m12, v1, v2

    def reference_torque(k: int, q1: float, q2: float, w1: float, w2: float):
        """``M-bar``, ``v``, ``N-bar`` and ``tau_r = M-bar v + N-bar``, eq. (4)."""
        m11, m12, v1, v2 = outer(k, q1, q2, w1, w2)
        hs, g2 = hb * sin(q2), k2 * cos(q1 + q2)
        n1, n2 = -hs * (2 * w1 * w2 + w2 * w2) + k1 * cos(q1) + g2, hs * w1 * w1 + g2
        return m11, m12, n1, n2, m11 * v1 + m12 * v2 + n1, m12 * v1 + d3 * v2 + n2

    return outer, reference_torque


@register_fast_law(TwoLinkArm, CT)
def _two_link_ct(observer: Observer | None, context: DigitalContext) -> Law:
    """:func:`~imdob.digital.controller.computed_torque` of the 2-link arm on floats."""
    reference_torque = _two_link_outer(context)[1]
    sat = context.saturate

    def computed_torque(k: int, q: Vector, w: Vector) -> tuple[Vector, Vector]:
        tau = reference_torque(k, *q, *w)[4:]
        return tau, sat(tau)

    return computed_torque


@register_fast_law(TwoLinkArm, InternalModelObserver.name)
def _two_link_proposed(observer: Observer | None, context: DigitalContext) -> Law:
    """:meth:`InternalModelObserver.digital_law` of the 2-link arm on floats: the zeta
    filter's 2 x 2 low-pass in closed form (:meth:`Discretization.lowpass_2x2`), NumPy only for
    the ``2 x nu`` internal-model update."""
    assert isinstance(observer, InternalModelObserver)
    outer = _two_link_outer(context)[0]
    method, T, sat = context.method, context.sample_period, context.saturate
    d3, lowpass = context.model.d3, method.lowpass_2x2
    g1, g2 = observer.gains(2).tolist()
    Tg1, Tg2 = T * g1, T * g2
    ext, dd = internal_model_recursion(observer.internal_model, method, T)
    nu = ext.shape[0] - 1
    row = np.zeros((2, nu + 1))  # eta(0) = 0
    xi = [0.0, 0.0]  # the state of the zeta filter

    def proposed(k: int, q: Vector, w: Vector) -> tuple[Vector, Vector]:
        nonlocal row
        (q1, q2), (w1, w2) = q, w
        m11, m12, v1, v2 = outer(k, q1, q2, w1, w2)
        det = m11 * d3 - m12 * m12
        s1, s2 = Tg1 / det, Tg2 / det  # S = Ts M-bar^-1 K / sigma
        (p11, p12, p21, p22), (f11, f12, f21, f22) = lowpass(
            s1 * d3, -s2 * m12, -s1 * m12, s2 * m11
        )
        if k == 0:
            xi[:] = [w1, w2]  # zeta(0) = q'(0): the filter starts at rest
        x1, x2 = xi[0] - w1, xi[1] - w2
        x1, x2 = p11 * x1 + p12 * x2, p21 * x1 + p22 * x2  # zeta - q'
        xi[:] = [w1 + f11 * x1 + f12 * x2, w2 + f21 * x1 + f22 * x2]
        r1 = m11 * v1 + m12 * v2 + g1 * x1  # r = tau_r - tau_p-hat
        r2 = m12 * v1 + d3 * v2 + g2 * x2
        tau1, tau2 = row.item(0, nu) + dd * r1, row.item(1, nu) + dd * r2
        u1, u2 = sat((tau1, tau2))
        row[0, nu], row[1, nu] = r1 + (u1 - tau1) / dd, r2 + (u2 - tau2) / dd
        row = row @ ext
        return (tau1, tau2), (u1, u2)

    return proposed


@register_fast_law(TwoLinkArm, ChenObserver.name)
def _two_link_chen(observer: Observer | None, context: DigitalContext) -> Law:
    """:meth:`ChenObserver.digital_law` of the 2-link arm on floats: ``S = Ts X M-bar^-1`` and
    its low-pass in closed form."""
    assert isinstance(observer, ChenObserver)
    reference_torque = _two_link_outer(context)[1]
    method, T, sat = context.method, context.sample_period, context.saturate
    d3, lowpass = context.model.d3, method.lowpass_2x2
    x11, x12, x21, x22 = observer.gain(2).ravel().tolist()
    implicit = method.name == "tustin"
    limits = context.torque_limits
    xi = [0.0, 0.0]  # Chen's z, carried to the next sample

    def chen(k: int, q: Vector, w: Vector) -> tuple[Vector, Vector]:
        (q1, q2), (w1, w2) = q, w
        m11, m12, n1, n2, tr1, tr2 = reference_torque(k, q1, q2, w1, w2)
        xw1, xw2 = x11 * w1 + x12 * w2, x21 * w1 + x22 * w2
        det = m11 * d3 - m12 * m12  # S = Ts X M-bar^-1
        s11, s12 = T * (x11 * d3 - x12 * m12) / det, T * (x12 * m11 - x11 * m12) / det
        s21, s22 = T * (x21 * d3 - x22 * m12) / det, T * (x22 * m11 - x21 * m12) / det
        (p11, p12, p21, p22), (f11, f12, f21, f22) = lowpass(s11, s12, s21, s22)
        if k == 0 or not implicit:
            z1, z2 = (-xw1, -xw2) if k == 0 else (xi[0], xi[1])  # d-hat(0) = 0
            tau1, tau2 = tr1 - z1 - xw1, tr2 - z2 - xw2
            u1, u2 = sat((tau1, tau2))
        else:  # z = c + Psi (xi - c), c = N-bar - sat(tau) - X q': tau = a + (I - Psi) sat(tau)
            b1, b2 = n1 - xw1, n2 - xw2
            e1, e2 = xi[0] - b1, xi[1] - b2
            a1 = tr1 - xw1 - b1 - p11 * e1 - p12 * e2
            a2 = tr2 - xw2 - b2 - p21 * e1 - p22 * e2
            tau1 = a1 + s11 / 2 * a1 + s12 / 2 * a2  # (I - (I - Psi))^-1 = I + S / 2
            tau2 = a2 + s21 / 2 * a1 + s22 / 2 * a2
            u1, u2 = sat((tau1, tau2))
            if (u1, u2) != (tau1, tau2):
                D = np.eye(2) - np.array([[p11, p12], [p21, p22]])
                tau1, tau2 = solve_saturated((a1, a2), D, limits).tolist()
                u1, u2 = sat((tau1, tau2))
            z1, z2 = tr1 - xw1 - tau1, tr2 - xw2 - tau2
        c1, c2 = n1 - u1 - xw1, n2 - u2 - xw2
        y1, y2 = z1 - c1, z2 - c2
        xi[:] = [c1 + f11 * y1 + f12 * y2, c2 + f21 * y1 + f22 * y2]
        return (tau1, tau2), (u1, u2)

    return chen


@register_fast_law(TwoLinkArm, ClassicalDOB.name)
@register_fast_law(TwoLinkArm, ExtendedStateObserver.name)
def _two_link_acceleration(observer: Observer | None, context: DigitalContext) -> Law:
    """:meth:`AccelerationObserver.digital_law` of the 2-link arm on floats: the exported
    step's equations (:class:`~imdob.export.runtime.AccelerationStep`) with ``M-bar``,
    ``M-bar^-1`` and ``N-bar`` in closed form, NumPy only for the update of the two joints'
    chains (one block-diagonal ``2k x 2k`` product)."""
    assert isinstance(observer, AccelerationObserver)
    step = observer.digital_step(context)
    if step is None:  # the generic law says why, in one line
        return observer.digital_law(context)
    reference_torque = _two_link_outer(context)[1]
    d3, sat, limits = context.model.d3, context.saturate, context.torque_limits or ()
    k = step.C.shape[1]
    A = np.zeros((2 * k, 2 * k))
    A[:k, :k], A[k:, k:] = step.A
    B_rate, B_acc, rest = step.B_rate.ravel(), step.B_acc.ravel(), step.rest.ravel()
    C = np.zeros((2, 2 * k))
    C[0, :k], C[1, k:] = step.C
    (r1, r2), (a1, a2) = step.D_rate.tolist(), step.D_acc.tolist()
    implicit = bool(limits) and (a1 != 0 or a2 != 0)
    x = rest  # the chains' state, set at k = 0

    def acceleration(k_: int, q: Vector, w: Vector) -> tuple[Vector, Vector]:
        nonlocal x
        (q1, q2), (w1, w2) = q, w
        m11, m12, n1, n2, tr1, tr2 = reference_torque(k_, q1, q2, w1, w2)
        rates = np.repeat((w1, w2), k)  # q' of each joint, over its chain's states
        if k_ == 0:
            x = rest * rates  # at rest on the first q' (f-hat(0) = 0)
        c1, c2 = (C @ x).tolist()
        f1, f2 = c1 + r1 * w1, c2 + r2 * w2  # f-hat
        base1 = tr1 - m11 * f1 - m12 * f2 + a1 * n1  # M-bar (v - f-hat) + (1 + D_acc) N-bar
        base2 = tr2 - m12 * f1 - d3 * f2 + a2 * n2
        tau1, tau2 = base1 / (1.0 + a1), base2 / (1.0 + a2)
        u1, u2 = sat((tau1, tau2))
        if implicit and (u1, u2) != (tau1, tau2):
            tau1, tau2 = held_torque(
                np.array((tau1, tau2)), np.array((base1, base2)), step.D_acc, limits
            ).tolist()
            u1, u2 = sat((tau1, tau2))
        det = m11 * d3 - m12 * m12  # b = M-bar^-1 (u - N-bar)
        e1, e2 = u1 - n1, u2 - n2
        b1, b2 = (d3 * e1 - m12 * e2) / det, (m11 * e2 - m12 * e1) / det
        x = A @ x + B_rate * rates + B_acc * np.repeat((b1, b2), k)
        return (tau1, tau2), (u1, u2)

    return acceleration


def plant_integration_error(
    scenario: Scenario, run: DigitalRun, rtol: float = 1e-12, samples: int | None = None
) -> float:
    """The largest error of the run's Runge-Kutta steps over one sample [rad].

    Each sample interval is integrated again from the run's own ``(q_k, q'_k)`` with the torque
    ``u_k`` it applied, by :func:`scipy.integrate.solve_ivp` (DOP853, ``rtol``, ``atol = rtol *
    1e-2``) on ``q'' = M(q)^-1 (u + tau_d - N(q, q'))`` from the arm's ``inertia`` and ``bias``
    -- a right-hand side independent of both paths' (closed-form floats, ``aba``) -- and
    compared with the run's ``q_k+1``. (A comparison over the whole horizon in open loop would
    measure the arm's own instability instead: tiny differences grow like ``e^{3.6 t}`` under
    gravity on the paper's arm.)

    Parameters
    ----------
    scenario : Scenario
        The scenario the run was made with (its actual arm and disturbance).
    run : DigitalRun
    rtol : float
        Relative tolerance of the reference.
    samples : int, optional
        Check only the first ``samples`` intervals (default all).

    Returns
    -------
    float
        ``max_k max_i |q_i(t_k+1) - q_ref,i(t_k+1)|``.
    """
    from scipy.integrate import solve_ivp

    arm = scenario.arm("actual")
    n = arm.n
    disturbance = true_disturbance(scenario, run.settings)
    T = run.settings.sample_period
    count = run.t.size - 1 if samples is None else min(samples, run.t.size - 1)
    worst = 0.0
    for k in range(count):
        u = run.u[:, k]

        def f(t: float, x: np.ndarray, u: np.ndarray = u) -> np.ndarray:
            q, dq = x[:n], x[n:]
            torque = u + signals_at(disturbance, t) - arm.bias(q, dq)
            return np.concatenate([dq, np.linalg.solve(arm.inertia(q), torque)])

        y0 = np.concatenate([run.q[:, k], run.dq[:, k]])
        sol = solve_ivp(f, (k * T, (k + 1) * T), y0, method="DOP853", rtol=rtol, atol=rtol / 100)
        worst = max(worst, float(np.max(np.abs(sol.y[:n, -1] - run.q[:, k + 1]))))
    return worst


def task_torque(scenario: Scenario, samples: int = 500) -> float:
    """The largest torque the task asks of a joint [N m]: ``|M-bar(qd) qd'' + N-bar(qd, qd')|``
    on the reference plus the disturbance's ``|offset| + sum |amplitude|`` (the scale of the
    default divergence bound, :data:`DIVERGENCE_FACTOR` times it).

    Parameters
    ----------
    scenario : Scenario
    samples : int
        Grid points over the horizon.

    Returns
    -------
    float
    """
    model = scenario.arm("nominal")
    t = np.linspace(0.0, scenario.t_final, samples)
    q, dq, ddq = (signals_at(scenario.reference, t, order).T for order in (0, 1, 2))
    motion = np.array(
        [model.inertia(a) @ c + model.bias(a, b) for a, b, c in zip(q, dq, ddq, strict=True)]
    )
    dist = np.array(
        [abs(d.offset) + sum(abs(x.amplitude) for x in d.sinusoids) for d in scenario.disturbance]
    )
    return float(np.max(np.max(np.abs(motion), axis=0) + dist))
