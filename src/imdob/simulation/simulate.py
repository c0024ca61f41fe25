"""Closed-loop simulation of a scenario's arm (paper, Section V; any URDF arm) and its metrics.

:func:`simulate` assembles plant, controller (computed torque alone or with any registered
observer, :data:`imdob.controllers.CONTROLLERS`), reference and disturbance of a scenario into
a closed loop -- a fast path where one is registered for the plant's type and the observer
(:data:`~imdob.simulation.closed_loop.FAST_PATHS`: the fused 2-link loop of the paper's arm
for computed torque, the proposed observer and Chen's),
:class:`~imdob.simulation.generic_loop.GenericClosedLoop` for every other pair (a URDF arm on
Pinocchio, an observer without a fast path, an actual arm behind an actuator lag), with the
same states, tolerance rules and limits
-- integrates it with a stiff solver and the analytic Jacobian,
samples it on the scenario's uniform grid and returns a :class:`SimulationResult`. A run that
does not work is a result too: its ``status`` says how it ended (SciPy's ``OdeResult``
convention), its arrays hold what was computed up to then.

Statuses (:data:`~imdob.simulation.metrics.STATUSES`): ``0`` finished (reached ``t_final``);
``-1`` failed (the integrator gave up, with its message); ``-2`` diverged (a state left the
physical :class:`~imdob.simulation.closed_loop.RunLimits`: tracking error beyond two turns,
rate error beyond 1e3 rad/s, torque beyond 1e5 N m, or a value that is not finite); ``-3``
stopped (the run used its wall-time budget ``max_seconds``, default
:data:`DEFAULT_MAX_SECONDS`). Each
failure carries the time it was detected (``t_failure``) and which quantity.

What a run can resolve is checked before any work (:func:`check_resolution`, the rule of
:mod:`imdob.scenario.resolution` that every time integration applies): the output grid must
sample every frequency of the reference, of the disturbance and the outer loop's fastest mode
at least 8 times per period (else the metrics, a max and an rms over samples, would not be of
the signal), and the horizon may hold at most 100 000 periods of the fastest frequency of the
observer's own states
(:meth:`~imdob.observer.base.Observer.horizon_frequency`; the integrator follows each period
with about 13 steps, for the internal-model observer: ``frequencies = [0, 2, 3, 5, 1e4]`` at
sigma = 0.1 takes 213 000 steps over 16 000 periods).

Integrators (:data:`~imdob.simulation.integrators.INTEGRATORS`, ``method="LSODA"`` by default):
ODEPACK's LSODA through :func:`scipy.integrate.odeint` -- the whole integration and the grid
interpolation run in Fortran, Python is called only for ``f`` (6 us) and ``df/dy`` (45 us).
LSODA switches to BDF with Newton iterations on the analytic Jacobian as soon as the loop is
stiff (``SolverStats.stiff_share``, the share of output intervals ended in BDF, is 1.0 for the
proposed controller, 0.9995 for Chen's) and stays with Adams for the non-stiff computed-torque
loops. Its order selection matters here: the fast observer modes lie up to ~78 degrees from the
negative real axis, outside the stability wedge of BDF orders 4-5, and LSODA drops to order 3
where needed. ``"Radau"`` and ``"BDF"`` run :func:`scipy.integrate.solve_ivp` on the same ``f``
and Jacobian, for cross-checks (three to four times slower: Python work per step).

How a run stops early: ``f`` and ``df/dy`` are evaluated through a guard that, at the first
evaluation outside the limits or past the budget, records the time and the reason and from
then on returns NaN. Both integrators then end within a step (a NaN step is accepted or fails),
every sample written after that is NaN, and the result keeps the grid samples before it. An
exception would end :func:`~scipy.integrate.odeint` too, but it discards every sample computed.
A value outside the limits may be a trial state the integrator would have rejected (LSODA's
first Adams step at sigma = 1.5e-8 meets ``|tau1| > 1e5`` at t = 2.1e-8 s; the solution stays
below 34 N m), so the verdict comes from the solution: the run is repeated, unchecked, up to
the next grid sample; a sample outside the limits there is the divergence, else the run goes
on, unchecked up to that sample.

States are error coordinates (:mod:`imdob.simulation.closed_loop`), so ``atol`` bounds the error
of the small tracking errors themselves. ``rtol`` and ``atol`` apply to ``e``, ``e'`` and
``zeta`` (rad, rad/s). States in N m -- the filter states ``eta`` and Chen's ``z`` -- get
``atol * torque_scale`` (times the observer's :attr:`~imdob.observer.base.ErrorForm.state_scale`): a
torque error ``delta`` that lives for the observer's time scale ``T`` moves ``q'`` by about
``delta T / m`` (``m`` ~ 1-4 kg m^2 here), so the default is the observer's
:meth:`~imdob.observer.base.Observer.default_torque_scale` of ``10``: ``10 / sigma`` for the
proposed controller (``T = sigma``) and ``10`` for Chen's slow integral state. A uniform
``1e-10`` on ``eta`` makes the solver resolve components that sit near the rounding level of
``F eta + G tau``: ten times the steps (0.7 s instead of 0.07 s at sigma = 0.001) for angles that
were already within 4e-9 rad of a 1000x tighter run, which leaves every reported metric stable
to 3 digits. ``analysis/benchmark.py`` (accuracy section) has the measurements.

Metrics (``docs/theory.md``), on the scenario grid, of a finished run only: ``rms_error`` -- per
joint, rms of ``e = qd - q`` over the whole horizon; ``ss_max_error`` -- per joint, ``max |e|``
over the second half ``[t_final / 2, t_final]``; ``rms_diff_nominal`` -- per joint, rms of
``q - q-bar`` over the whole horizon against the ``nominal`` run. Each window is labelled with
its number of samples. Torque used against available (:class:`TorqueUse`): per joint, the peak
``|tau|`` of a finished run over the grid against the arm's ``effort`` limit (URDF arms; the
paper states none), reported and not enforced.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import io
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from imdob._display import Display
from imdob._io import write_text_atomic
from imdob.controllers import CONTROLLERS, Run
from imdob.errors import InputError, require_positive
from imdob.observer import OBSERVERS, InternalModelObserver, Observer
from imdob.observer.internal_model import Realization
from imdob.scenario import resolution
from imdob.scenario.model import Scenario, load_scenario
from imdob.simulation import figures
from imdob.simulation.closed_loop import FAST_PATHS, DivergenceError, FusedClosedLoop, RunLimits
from imdob.simulation.generic_loop import GenericClosedLoop
from imdob.simulation.integrators import (
    DEFAULT_MAX_SECONDS,
    INTEGRATORS,
    Integration,
    samples_until,
)
from imdob.simulation.metrics import (
    DIVERGED,
    FAILED,
    FINISHED,
    STOPPED,
    RunStatus,
    TrackingMetrics,
    tracking_metrics,
)

#: ``torque_scale`` numerator: ``atol * TORQUE_SCALE / T`` for torque states (module docstring).
TORQUE_SCALE = 10.0
#: Limits no finite value leaves: those of a loop whose evaluations are not checked.
_UNCHECKED = RunLimits(*(3 * (float(np.finfo(float).max),)))


@dataclass(frozen=True)
class SolverStats:
    """How the integration went (SciPy naming: ``nfev``, ``njev``, ``nlu``).

    ``nlu`` for LSODA equals ``njev``: ODEPACK factors the iteration matrix once per Jacobian
    evaluation. ``stiff_share`` is the share of output intervals LSODA ended with BDF (``None``
    for the other methods).
    """

    method: str
    rtol: float
    atol: float
    torque_atol: float | None
    nsteps: int
    nfev: int
    njev: int
    nlu: int
    wall_seconds: float
    stiff_share: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain dictionary."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class TorqueUse:
    """Per joint, the peak ``|tau|`` of a run against the arm's effort limit (not enforced).

    Enforcing the limits belongs to the digital implementation; here they are reported.

    Attributes
    ----------
    peak : tuple of float or None
        ``max |tau_i|`` over the grid [N m], the controller's output (``tau_d`` not included);
        ``None`` for a run that did not finish (its numbers are not results).
    effort : tuple of float
        The arm's limit per joint (URDF ``effort``); ``inf`` or ``0`` where the URDF gives none.
    """

    peak: tuple[float, ...] | None
    effort: tuple[float, ...]

    @property
    def limits(self) -> tuple[float | None, ...]:
        """The effort limits, ``None`` where a limit is not a positive finite number."""
        return tuple(e if 0 < e < math.inf else None for e in self.effort)

    @property
    def used(self) -> tuple[float | None, ...] | None:
        """``peak / effort`` per joint (``None`` for an absent limit), or ``None`` (no peak)."""
        if self.peak is None:
            return None
        return tuple(
            None if e is None else p / e for p, e in zip(self.peak, self.limits, strict=True)
        )

    def to_dict(self) -> dict[str, Any]:
        """``torque_peak``, ``effort`` and ``effort_used``."""
        used = self.used
        return {
            "torque_peak": None if self.peak is None else list(self.peak),
            "effort": list(self.limits),
            "effort_used": None if used is None else list(used),
        }


@dataclass(frozen=True, repr=False)
class SimulationResult(RunStatus):
    """One closed-loop run sampled on the scenario grid. Arrays are ``(n, K)`` (joint, sample).

    A run that did not finish holds the ``K`` grid samples before ``t_failure``.

    Attributes
    ----------
    controller : str
        A name of :data:`imdob.controllers.CONTROLLERS` (the observer's name for an observer).
    scenario : Scenario
        The scenario actually simulated (``sigma``, ``alpha_poles`` overrides applied).
    t : ndarray, shape (K,)
    q, dq, qd, e, tau, tau_d : ndarray, shape (n, K)
        Angles, rates, reference, tracking error ``qd - q``, applied torque (controller
        output, without ``tau_d``) and disturbance torque.
    states : mapping of str to ndarray
        Controller states: ``zeta`` ``(n, K)`` and ``eta`` (or ``chi``) ``(n, nu, K)``, or Chen's
        ``z`` ``(n, K)``; empty for computed torque.
    solver : SolverStats
    status : int
        A key of :data:`~imdob.simulation.metrics.STATUSES`: 0 finished, -1 failed, -2
        diverged, -3 stopped.
    message : str
        How the run ended, one sentence (time and quantity for a failure).
    t_failure : float or None
        Simulation time [s] at which the failure was detected; ``None`` when finished.
    observer : Observer or None
        The observer run (``None`` for ``nominal`` and ``ct``).
    """

    controller: str
    scenario: Scenario
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    qd: np.ndarray
    e: np.ndarray
    tau: np.ndarray
    tau_d: np.ndarray
    states: Mapping[str, np.ndarray] = field(repr=False)
    solver: SolverStats
    status: int = FINISHED
    message: str = "finished"
    t_failure: float | None = None
    observer: Observer | None = None

    @property
    def sigma(self) -> float | None:
        """``sigma`` of an observer that has one (the proposed controller's), else ``None``."""
        sigma = getattr(self.observer, "sigma", None)
        return None if sigma is None else float(sigma)

    # ------------------------------------------------------------------ metrics
    def metrics(self, nominal: SimulationResult | None = None) -> TrackingMetrics:
        """``rms_error``, ``ss_max_error`` and, given the nominal run, ``rms_diff_nominal``.

        Parameters
        ----------
        nominal : SimulationResult, optional
            The ``nominal`` run on the same grid, for ``rms_diff_nominal``.

        Returns
        -------
        TrackingMetrics

        Raises
        ------
        SimulationError
            This run (or ``nominal``) did not finish: it has no metrics.
        InputError
            ``nominal`` is sampled on another grid.

        Examples
        --------
        >>> r = simulate(controller="ct")
        >>> [round(x, 3) for x in r.metrics().ss_max_error]
        [0.136, 0.676]
        """
        self.raise_for_status()
        reference = None
        if nominal is not None:
            nominal.raise_for_status()
            reference = (nominal.t, nominal.q)
        return tracking_metrics(self.t, self.e, self.tau, q=self.q, nominal=reference)

    def torque_use(self) -> TorqueUse | None:
        """Peak ``|tau|`` per joint against the effort limits of the arm the torque drove.

        Returns
        -------
        TorqueUse or None
            ``None`` when the arm states no limits (the paper's arm); its ``peak`` is ``None``
            for a run that did not finish.
        """
        # an observer's run drives the actual arm (its class may be unregistered by now)
        run = CONTROLLERS.get(self.controller)
        effort = self.scenario.arm("actual" if run is None else run.arm).effort
        if effort is None:
            return None
        peak = tuple(float(x) for x in np.max(np.abs(self.tau), axis=1)) if self.success else None
        return TorqueUse(peak, tuple(float(x) for x in effort))

    def to_dict(self, nominal: SimulationResult | None = None) -> dict[str, Any]:
        """The ``imdob simulate --json`` object (no trajectories).

        A run that did not finish has ``None`` for every metric and window: its numbers are
        not results. ``samples`` counts the samples computed. For an arm with effort limits
        (URDF arms) :meth:`torque_use` adds ``torque_peak``, ``effort`` and ``effort_used``
        (the first and last ``None`` for a run that did not finish).

        Parameters
        ----------
        nominal : SimulationResult, optional
            The finished ``nominal`` run, for ``rms_diff_nominal``.

        Returns
        -------
        dict
            Plain values (complex ``alpha_poles`` become ``{"re", "im"}`` in JSON).
        """
        out: dict[str, Any] = {
            "controller": self.controller,
            "scenario": self.scenario.name,
            "sigma": self.sigma,
            "t_final": self.scenario.t_final,
            "samples": int(self.t.size),
            "status": self.status,
            "outcome": self.outcome,
            "success": self.success,
            "message": self.message,
            "t_failure": self.t_failure,
        }
        if self.success:
            out.update(self.metrics(nominal).to_dict())
        else:
            out.update(rms_error=None, ss_max_error=None, windows=None)
            if nominal is not None:
                out["rms_diff_nominal"] = None
        use = self.torque_use()
        if use is not None:
            out.update(use.to_dict())
        out["wall_seconds"] = self.solver.wall_seconds
        out["solver"] = self.solver.to_dict()
        if isinstance(self.observer, InternalModelObserver):  # the roots as given, exactly
            out["alpha_poles"] = [complex(p) for p in self.observer.poles]
        return out

    # ------------------------------------------------------------------ output
    def trajectory_csv(self) -> str:
        """CSV text: ``t, q1.., qd1.., e1.., tau1..`` per sample (full float precision)."""
        n = self.q.shape[0]
        header = ["t"] + [f"{name}{i + 1}" for name in ("q", "qd", "e", "tau") for i in range(n)]
        table = np.vstack([self.t, self.q, self.qd, self.e, self.tau]).T
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(header)
        writer.writerows([repr(float(v)) for v in row] for row in table)
        return buffer.getvalue()

    def write_trajectory(self, path: str | Path) -> Path:
        """Write :meth:`trajectory_csv` atomically (temporary file + rename) and return the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        return write_text_atomic(path, self.trajectory_csv())

    def _display(self) -> Display:
        sigma = "" if self.sigma is None else f", sigma = {self.sigma:g}"
        return f"{self.controller} run of {self.scenario.name}{sigma}", self._run_rows()

    def plot(
        self, kind: str = "angles", *, ax: Axes | None = None, labels: Sequence[str] | None = None
    ) -> Figure:
        """The run over time: :func:`imdob.simulation.figures.tracking`."""
        return figures.tracking(self, kind, ax=ax, labels=labels)


# ---------------------------------------------------------------------------- resolution
def resolve_controller(
    scenario: Scenario, controller: str | Observer
) -> tuple[str, Run, Observer | None]:
    """``(name, run, observer)`` of a run: a name of :data:`imdob.controllers.CONTROLLERS`
    (``nominal``, ``ct`` or an observer's name, the scenario's instance of it) or an instance of
    a registered observer (one line for anything else).

    Examples
    --------
    >>> name, run, observer = resolve_controller(load_scenario(), "chen")
    >>> name, run.arm, observer.c
    ('chen', 'actual', 1000.0)
    """
    if isinstance(controller, str):
        run = CONTROLLERS.choose(controller)
        observer = None if run.observer is None else scenario.observer(run.observer)
        return controller, run, observer
    observer = OBSERVERS.check_instance(controller, "controller")
    return observer.name, CONTROLLERS[observer.name], observer


def check_resolution(scenario: Scenario, controller: str | Observer = "proposed") -> None:
    """Refuse, before any work, a run that its grid or horizon cannot resolve:
    :func:`imdob.scenario.resolution.check_resolution` for the run's observer.

    Parameters
    ----------
    scenario : Scenario
        Grid, signals, gains and observers.
    controller : str or Observer
        As for :func:`simulate`.

    Raises
    ------
    InputError
        One line naming the parameter, its value and the rule.

    Examples
    --------
    >>> check_resolution(load_scenario().replace(samples=20))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: simulation.samples must give 8 samples per period ... got 20
    """
    resolution.check_resolution(scenario, resolve_controller(scenario, controller)[2])


# ---------------------------------------------------------------------------- simulate
def simulate(
    scenario: Scenario | None = None,
    controller: str | Observer = "proposed",
    *,
    sigma: float | None = None,
    alpha_poles: Sequence[complex] | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    torque_scale: float | None = None,
    method: str = "LSODA",
    realization: Realization | None = None,
    limits: RunLimits | None = None,
    max_seconds: float = DEFAULT_MAX_SECONDS,
) -> SimulationResult:
    """Simulate one closed loop of the paper on the scenario's sample grid (any arm).

    A run that diverges, that the integrator cannot finish or that uses up its budget is
    returned with its ``status`` (never raised): see :class:`SimulationResult`.

    Parameters
    ----------
    scenario : Scenario, optional
        Default: the paper scenario.
    controller : str or Observer
        A name of :data:`imdob.controllers.CONTROLLERS`: ``nominal``, computed torque on the
        nominal plant, no disturbance (the paper's ``q-bar``); ``ct``, computed torque on the
        actual plant with the disturbance; an observer's name (``proposed``: the paper's
        controller; ``chen``: Chen's observer [11]; ...), the scenario's instance of it. Or an
        instance of a registered observer (:data:`imdob.observer.OBSERVERS`), run as given on
        the actual, disturbed plant.
    sigma, alpha_poles : optional
        Override the scenario's ``sigma`` and roots of ``p_alpha`` (and so its proposed
        observer's).
    rtol, atol : float, optional
        Default: the scenario's (``1e-8``, ``1e-10`` for the paper).
    torque_scale : float, optional
        ``atol`` factor for states in N m; default the observer's
        :meth:`~imdob.observer.base.Observer.default_torque_scale` of ``10``: ``10 / sigma``
        (proposed controller) or ``10`` (Chen) -- see the module docstring.
    method : {"LSODA", "Radau", "BDF"}
        Integrator (:data:`imdob.simulation.integrators.INTEGRATORS`).
    realization : {"scaled", "paper"}, optional
        Coordinates of the internal-model filter: ``eta`` or the paper's ``chi``
        (``observer.replace(realization=...)``; default: the observer's own, ``eta``); only
        for an observer with that parameter.
    limits : RunLimits, optional
        Physical sanity bounds; outside them the run has diverged (default
        :class:`~imdob.simulation.closed_loop.RunLimits`).
    max_seconds : float
        Wall-time budget [s]; a run that uses it up is ``stopped``.

    Returns
    -------
    SimulationResult

    Raises
    ------
    InputError
        Bad controller, method, tolerance, budget or realization, or a grid or horizon the run
        cannot resolve (:func:`check_resolution`).

    Examples
    --------
    >>> r = simulate(controller="proposed", sigma=0.01)
    >>> r.t.size, r.q.shape, sorted(r.states), r.status
    (10001, (2, 10001), ['eta', 'zeta'], 0)
    """
    scenario = load_scenario() if scenario is None else scenario
    changes: dict[str, Any] = {}
    if sigma is not None:
        changes["sigma"] = sigma
    if alpha_poles is not None:
        changes["alpha_poles"] = tuple(complex(p) for p in alpha_poles)
    if changes:
        scenario = scenario.replace_observer("proposed", **changes)
    name, run_choice, observer = resolve_controller(scenario, controller)
    if realization is not None:
        # every observer is a frozen dataclass of its parameters (Observer's contract)
        params = (
            {f.name for f in dataclasses.fields(observer)}
            if dataclasses.is_dataclass(observer)
            else ()
        )
        if observer is None or "realization" not in params:
            raise InputError.rule(
                "realization",
                f"be given for an observer with that parameter, not {name}",
                realization,
            )
        observer = observer.replace(realization=realization)
    integrate = INTEGRATORS.choose(method)
    rtol = scenario.rtol if rtol is None else rtol
    atol = scenario.atol if atol is None else atol
    if not 0 < rtol < 1:
        raise InputError.rule("rtol", "be in (0, 1)", rtol)
    require_positive("atol", atol)
    require_positive("max_seconds", max_seconds)
    if torque_scale is None:
        torque_scale = (
            TORQUE_SCALE if observer is None else observer.default_torque_scale(TORQUE_SCALE)
        )
    require_positive("torque_scale", torque_scale)
    check_resolution(scenario, controller if observer is None else observer)

    disturbance = scenario.disturbance if run_choice.disturbed else None
    plant, model = scenario.arm(run_choice.arm), scenario.arm("nominal")
    lag = scenario.actuator if run_choice.arm == "actual" else None
    fast = FAST_PATHS.get((type(plant), None if observer is None else observer.name))
    usable = fast is not None and fast.supports(observer) and type(model) is type(plant)
    closed_loop: Callable[..., FusedClosedLoop | GenericClosedLoop] = (
        fast if usable and fast is not None else GenericClosedLoop
    )
    if lag is not None:  # the fast paths have no actuator states
        closed_loop = functools.partial(GenericClosedLoop, actuator=lag)
    loop, free = (
        closed_loop(
            plant,
            observer,
            model,
            scenario.kp,
            scenario.kd,
            scenario.reference,
            disturbance,
            limits=bounds,
        )
        for bounds in (limits, _UNCHECKED)
    )
    grid = scenario.time_grid
    y0 = loop.initial_state(np.array(scenario.q0), np.array(scenario.dq0))
    atol_vector = atol * loop.tolerance_scale(torque_scale)
    _check_time_scale(loop.jacobian(float(grid[0]), y0), scenario.t_final)
    deadline = time.perf_counter() + max_seconds
    guard = _Guard(loop, free, max_seconds, deadline)
    while True:
        run = integrate(guard.rhs, guard.jacobian, y0, grid, rtol, atol_vector, method)
        if not guard.suspect:
            break
        # an evaluation left the limits: a trial step of the integrator, or the solution? The
        # same run unchecked up to the next grid sample tells (the same steps up to there)
        assert guard.stop is not None
        k = min(max(int(np.searchsorted(grid, guard.stop[1])), 1), grid.size - 1)
        trial = _Guard(loop, free, max_seconds, deadline, t_grace=math.inf)
        confirm = integrate(trial.rhs, trial.jacobian, y0, grid[: k + 1], rtol, atol_vector, method)
        if trial.stop is not None or k == grid.size - 1 or _violation(loop, grid, confirm):
            guard, run = trial, confirm
            break
        # go on, unchecked up to that sample (each round reaches a later one)
        guard = _Guard(loop, free, max_seconds, deadline, t_grace=float(grid[k]))
    status, t_failure, message = _outcome(guard, run, grid, scenario.t_final, method)
    torque_atol = atol * torque_scale if loop.n_obs else None
    stats = SolverStats(
        method=method,
        rtol=rtol,
        atol=atol,
        torque_atol=torque_atol,
        **run.stats,
    )
    rows = run.rows if t_failure is None else min(run.rows, samples_until(grid, t_failure))
    data = loop.from_error_coordinates(grid[:rows], run.Y[:, :rows])
    # a sample outside the limits between two evaluations of f is earlier evidence
    found = _violation(loop, grid, run, rows, data)
    if found is not None:
        rows, reason = found
        status, t_failure = DIVERGED, float(grid[rows])
        message = f"diverged at t = {t_failure:.4g} s: {reason}"
        data = {k: v[..., :rows] for k, v in data.items()}
    t = grid[:rows].copy()
    for array in (t, *data.values()):
        array.flags.writeable = False  # the result is a record: frozen, arrays included
    keys = ("q", "dq", "qd", "e", "tau", "tau_d")
    states = MappingProxyType({k: v for k, v in data.items() if k not in keys})
    return SimulationResult(
        name,
        scenario,
        t,
        q=data["q"],
        dq=data["dq"],
        qd=data["qd"],
        e=data["e"],
        tau=data["tau"],
        tau_d=data["tau_d"],
        states=states,
        solver=stats,
        status=status,
        message=message,
        t_failure=t_failure,
        observer=observer,
    )


def _check_time_scale(jacobian: np.ndarray, t_final: float) -> None:
    """Refuse a loop whose fastest mode the integrator cannot step at near ``t_final``.

    A step of the fastest mode's time scale ``1 / |lambda|max`` (``lambda`` the eigenvalues of
    ``df/dy`` at the initial state) must change ``t`` in double precision up to ``t_final``:
    ``|lambda|max * t_final * eps < 1`` (for the proposed observer on the paper's arm
    ``|lambda|max = 345 / sigma``: sigma above 7.7e-13 for ``t_final = 10`` s). Below it LSODA
    fails or spends its budget on the transient (measured at sigma = 1e-14).

    Raises
    ------
    InputError
        The rule does not hold.
    """
    if not np.all(np.isfinite(jacobian)):
        return  # the run reports the state that is not finite
    fastest = float(np.max(np.abs(np.linalg.eigvals(jacobian)), initial=0.0))
    eps = float(np.finfo(float).eps)
    if fastest * t_final * eps >= 1:
        raise InputError.rule(
            "the fastest closed-loop mode's time scale 1 / |lambda|max",
            f"exceed eps * t_final = {eps * t_final:.3g} s (so that the integrator can step at "
            "it over the horizon; sigma, mu or the gains set it)",
            float(f"{1 / fastest:.3g}"),
        )


# ---------------------------------------------------------------------------- integration
class _Guard:
    """``f`` and ``df/dy`` of a loop that stop the run at the first evaluation outside its limits
    or past the budget: the time and reason are kept in ``stop`` and every later evaluation
    returns NaN (module docstring).

    Up to ``t_grace`` the evaluations are those of ``free``, the same loop with limits no
    finite value leaves: there the integrator's rejected trial states go unchecked.
    ``suspect`` says that the run was stopped by a value outside the limits, which the
    solution (the grid samples) has to confirm.
    """

    def __init__(
        self,
        loop: FusedClosedLoop | GenericClosedLoop,
        free: FusedClosedLoop | GenericClosedLoop,
        max_seconds: float,
        deadline: float,
        t_grace: float = -math.inf,
    ) -> None:
        self.loops = (loop, free)
        self.max_seconds = max_seconds
        self.deadline = deadline
        self.t_grace = t_grace
        self.stop: tuple[int, float, str] | None = None
        self.suspect = False
        self._nan = np.full(loop.n_states, np.nan)
        self._nan_jacobian = np.full((loop.n_states, loop.n_states), np.nan)

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """``f(t, y)``, or NaN once stopped."""
        return self._call("rhs", t, y, self._nan)

    def jacobian(self, t: float, y: np.ndarray) -> np.ndarray:
        """``df/dy (t, y)``, or NaN once stopped."""
        return self._call("jacobian", t, y, self._nan_jacobian)

    def _call(self, name: str, t: float, y: np.ndarray, nan: np.ndarray) -> np.ndarray:
        if self.stop is None and self._running(t):
            try:
                loop = self.loops[1] if t <= self.t_grace else self.loops[0]
                return getattr(loop, name)(t, y)
            except (ArithmeticError, ValueError) as exc:
                self._diverged(t, exc)
        return nan

    def _running(self, t: float) -> bool:
        if time.perf_counter() <= self.deadline:
            return True
        self.stop = (STOPPED, t, "")
        return False

    def _diverged(self, t: float, exc: Exception) -> None:
        if isinstance(exc, DivergenceError):
            self.stop = (DIVERGED, exc.t, exc.reason)
            self.suspect = True
        else:  # overflow or a math domain error: a state is not finite
            self.stop = (DIVERGED, t, f"a state is not finite ({exc})")


def _violation(
    loop: FusedClosedLoop | GenericClosedLoop,
    grid: np.ndarray,
    run: Integration,
    rows: int | None = None,
    data: dict[str, np.ndarray] | None = None,
) -> tuple[int, str] | None:
    """The first of the first ``rows`` (default ``run.rows``) grid samples of ``run`` outside
    the loop's limits (:meth:`~imdob.simulation.closed_loop.RunLimits.first_violation`)."""
    rows = run.rows if rows is None else rows
    if data is None:
        data = loop.from_error_coordinates(grid[:rows], run.Y[:, :rows])
    n = data["e"].shape[0]
    return loop.limits.first_violation(data["e"], run.Y[n : 2 * n, :rows], data["tau"])


def _outcome(
    guard: _Guard, run: Integration, t: np.ndarray, t_final: float, method: str
) -> tuple[int, float | None, str]:
    """``(status, t_failure, message)`` of a run."""
    if guard.stop is not None:
        status, when, reason = guard.stop
        if status == STOPPED:
            return (
                status,
                when,
                f"stopped after {guard.max_seconds:g} s of wall time (the budget max_seconds) "
                f"at t = {when:.4g} s of {t_final:g} s",
            )
        return status, when, f"diverged at t = {when:.4g} s: {reason}"
    if run.failure is not None:
        when, reason = run.failure
        return FAILED, when, f"failed at t = {when:.4g} s: {method} gave up: {reason}"
    if run.rows < t.size:
        when = float(t[run.rows])
        return DIVERGED, when, f"diverged at t = {when:.4g} s: a state is not finite"
    return FINISHED, None, f"finished: reached t_final = {t_final:g} s"
