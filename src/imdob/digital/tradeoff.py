"""What each choice costs: a ``sigma`` sweep at the sample rate, and frequency mismatch.

:func:`sigma_sweep` runs the sampled-data simulation (:mod:`imdob.digital.simulate`) of every
observer with a ``sigma`` pairing (:data:`PAIRINGS`) over a grid of ``sigma`` at the
scenario's sample rate and sensors, and reports per run the steady-state error, the rms and
peak applied torque (against the torque limits), and the rms torque noise -- the rms
difference to the same run with exact sensors, i.e. what quantization and noise put into the
torque. The proposed observer is swept in ``sigma`` itself, Chen's at the same observer
bandwidth, ``c = mu / sigma`` (its fast loop is about ``c / m-bar``, the proposed one's ``mu /
(sigma m-bar)``; the paper's ``c = 1000`` is ``sigma = mu / 1000``). Each point also carries
the linear prediction (stable or not at the rate) and the sweep carries each observer's
stability boundary in ``sigma``.

:func:`mismatch_study` shows what the internal model buys when the true disturbance
frequencies are off by a relative ``m`` (0 to 5 %): the notch depth ``||e / tau_d||`` of the
discrete loop at ``w_k (1 + m)`` and the simulated steady-state error with the disturbance's
frequencies moved by ``m``, for every observer of the scenario -- those with a pairing at a
``sigma`` that is stable at the rate, the others at the scenario's parameters.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from imdob._display import Display, Displayed, data_frame
from imdob.digital import figures
from imdob.digital.linear import (
    Boundary,
    DigitalLoop,
    internal_model_observer,
    sigma_boundary,
    sigma_floor,
    with_sigma,
)
from imdob.digital.simulate import DigitalRun, simulate_digital
from imdob.loop.linear import LinearLoop
from imdob.observer import ChenObserver, InternalModelObserver, Observer
from imdob.scenario.digital import DigitalSettings
from imdob.scenario.model import Scenario

if TYPE_CHECKING:
    import pandas as pd


@dataclass(frozen=True)
class Pairing:
    """How an observer class is set to the proposed observer's bandwidth at ``sigma``.

    Attributes
    ----------
    changes : callable
        ``changes(sigma, mu) -> {parameter: value}`` for :meth:`Observer.replace`.
    note : str
        For legends and tables (``"c = mu / sigma"``; empty for ``sigma`` itself).
    """

    changes: Callable[[float, float], dict[str, float]]
    note: str = ""

    def at(self, observer: Observer, sigma: float, mu: float) -> Observer:
        """``observer`` at ``sigma`` (and the proposed observer's ``mu``)."""
        return observer.replace(**self.changes(sigma, mu))


#: The observer classes a ``sigma`` sweep varies: the internal-model observer in ``sigma``,
#: Chen's at the same bandwidth ``c = mu / sigma`` (the largest ``mu`` for per-joint gains).
#: Observers of other classes keep their scenario parameters (they appear in the mismatch
#: study, not in the sweep).
PAIRINGS: dict[type[Observer], Pairing] = {
    InternalModelObserver: Pairing(lambda sigma, mu: {"sigma": sigma}),
    ChenObserver: Pairing(lambda sigma, mu: {"c": mu / sigma}, "c = mu / sigma"),
}
#: Relative frequency mismatches of the simulated runs of :func:`mismatch_study`.
DEFAULT_MISMATCHES: tuple[float, ...] = (0.0, 0.01, 0.02, 0.05)


def exact_sensors(settings: DigitalSettings) -> DigitalSettings:
    """``settings`` with ``q`` and ``q'`` measured exactly (rate, method, delay, limits kept).

    Parameters
    ----------
    settings : DigitalSettings

    Returns
    -------
    DigitalSettings
    """
    return dataclasses.replace(
        settings,
        encoder_resolution=0.0,
        velocity="exact",
        velocity_cutoff=0.0,
        angle_noise=0.0,
        velocity_noise=0.0,
    )


def paired(observers: Sequence[Observer], sigma: float, mu: float) -> tuple[Observer, ...]:
    """Each observer at ``sigma`` through its :data:`PAIRINGS` entry (unchanged without one).

    Parameters
    ----------
    observers : sequence of Observer
    sigma : float
        The proposed observer's ``sigma``.
    mu : float
        The proposed observer's ``mu``.

    Returns
    -------
    tuple of Observer
    """
    return tuple(
        PAIRINGS[type(o)].at(o, sigma, mu) if type(o) in PAIRINGS else o for o in observers
    )


@dataclass(frozen=True)
class SweepPoint:
    """One run of :func:`sigma_sweep`.

    Attributes
    ----------
    observer : str
        Its name.
    sigma : float
        The proposed observer's ``sigma``, or the one matching the observer's parameters
        (Chen's ``c = mu / sigma``).
    chen_c : float or None
        Chen's ``c`` (``None`` for other observers).
    predicted_stable : bool
        The linear prediction at the rate (coupled arm at ``q*``).
    outcome, message : str
        The simulated run's outcome (:attr:`DigitalRun.outcome`) and how it ended.
    ss_max_error, rms_torque, peak_torque, rms_torque_noise : tuple of float or None
        Per joint (``None`` for a diverged run); the noise is 0 with exact sensors.
    saturated_share : float or None
    """

    observer: str
    sigma: float
    chen_c: float | None
    predicted_stable: bool
    outcome: str
    message: str
    ss_max_error: tuple[float, ...] | None
    rms_torque: tuple[float, ...] | None
    peak_torque: tuple[float, ...] | None
    rms_torque_noise: tuple[float, ...] | None
    saturated_share: float | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return dataclasses.asdict(self)


@dataclass(frozen=True, repr=False)
class SigmaSweep(Displayed):
    """The trade-off over ``sigma`` (module docstring). Build with :func:`sigma_sweep`.

    Attributes
    ----------
    settings : DigitalSettings
    sigmas : tuple of float
    points : tuple of SweepPoint
        Per swept observer (registry order), each over ``sigmas``.
    boundaries : dict of str to Boundary
        The stable interval in ``sigma`` of each observer (Chen's through ``c = mu / sigma``).
    mu : float
    notes : dict of str to str
        The pairing of each observer (:attr:`Pairing.note`).
    """

    settings: DigitalSettings
    sigmas: tuple[float, ...]
    points: tuple[SweepPoint, ...]
    boundaries: dict[str, Boundary]
    mu: float
    notes: dict[str, str]

    @property
    def observers(self) -> tuple[str, ...]:
        """The names of the swept observers, in order."""
        return tuple(dict.fromkeys(p.observer for p in self.points))

    def of(self, observer: str) -> tuple[SweepPoint, ...]:
        """The points of one observer, in the order of :attr:`sigmas`."""
        return tuple(p for p in self.points if p.observer == observer)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "settings": self.settings.to_dict(),
            "sigmas": list(self.sigmas),
            "chen_pairing": "c = mu / sigma",
            "points": [p.to_dict() for p in self.points],
            "boundaries": {k: b.to_dict() for k, b in self.boundaries.items()},
        }

    def to_pandas(self) -> pd.DataFrame:
        """One row per run as a :class:`pandas.DataFrame`: index ``(observer, sigma)``, columns
        ``chen_c``, ``predicted_stable``, ``outcome``, ``saturated_share`` and the per-joint
        metrics ``ss_max_error1``, ``rms_torque1``, ... (NaN for a diverged run).
        """
        points = self.points
        n = max((len(p.ss_max_error) for p in points if p.ss_max_error is not None), default=0)
        columns: dict[str, list[Any]] = {
            "chen_c": [p.chen_c for p in points],
            "predicted_stable": [p.predicted_stable for p in points],
            "outcome": [p.outcome for p in points],
            "saturated_share": [p.saturated_share for p in points],
        }
        for name in ("ss_max_error", "rms_torque", "peak_torque", "rms_torque_noise"):
            for j in range(n):
                values = [getattr(p, name) for p in points]
                columns[f"{name}{j + 1}"] = [np.nan if v is None else v[j] for v in values]
        index = ([p.observer for p in points], [p.sigma for p in points])
        return data_frame(columns, index, ("observer", "sigma"))

    def _display(self) -> Display:
        interval = {
            k: "none" if b.value is None else f"[{b.value:.4g}, {b.upper or 0.999:.4g}]"
            for k, b in self.boundaries.items()
        }
        diverged = sum(p.outcome != "finished" for p in self.points)
        return f"sigma sweep at {self.settings.sample_rate:g} Hz", [
            ("stable sigma interval", interval),
            ("runs not finished", f"{diverged} of {len(self.points)}"),
            ("observers", self.observers),
            ("sigmas", f"{len(self.sigmas)}, {self.sigmas[0]:.3g} to {self.sigmas[-1]:.3g}"),
        ]

    def plot(self, ax: Axes | None = None, kind: str = "ss_max_error") -> Figure:
        """One panel of :func:`imdob.digital.figures.plot_sweep` (``kind``: a point metric)."""
        return figures.plot_sweep(self, ax, kind)


def sigma_sweep(
    scenario: Scenario,
    settings: DigitalSettings,
    sigmas: Sequence[float],
    *,
    loop: LinearLoop | None = None,
    t_final: float | None = None,
) -> SigmaSweep:
    """Simulate every paired observer over ``sigmas`` at the rate and sensors of ``settings``.

    Parameters
    ----------
    scenario : Scenario
    settings : DigitalSettings
    sigmas : sequence of float
        Increasing, each in ``(0, 1)``.
    loop : LinearLoop, optional
        The linearised arm of the predictions (default :meth:`LinearLoop.from_scenario`).
    t_final : float, optional
        Horizon of the runs (default the scenario's).

    Returns
    -------
    SigmaSweep
    """
    loop = LinearLoop.from_scenario(scenario) if loop is None else loop
    im = internal_model_observer(loop)
    nu, mu = im.internal_model.nu, float(im.joint_gains(loop.n).max())
    swept = [o for o in loop.observers if type(o) in PAIRINGS]
    floor = sigma_floor(loop, settings.sample_period)
    exact = settings.exact_sensors
    boundaries, points = {}, []
    for observer in swept:
        pairing = PAIRINGS[type(observer)]
        base = DigitalLoop.from_settings(loop, settings, observer.name)

        def at(sigma: float, base: DigitalLoop = base, pairing: Pairing = pairing) -> DigitalLoop:
            start = base.loop.observer(base.controller)
            return base.replace(loop=base.loop.with_observer(pairing.at(start, sigma, mu)))

        boundaries[observer.name] = sigma_boundary(at, nu, floor=floor)
        for sigma in sigmas:
            obs = pairing.at(observer, sigma, mu)
            run = simulate_digital(scenario, settings, obs, t_final=t_final)
            clean = (
                run
                if exact
                else simulate_digital(scenario, exact_sensors(settings), obs, t_final=t_final)
            )
            points.append(_point(obs, sigma, at(sigma).stable, run, clean))
    notes = {o.name: PAIRINGS[type(o)].note for o in swept}
    return SigmaSweep(
        settings, tuple(float(s) for s in sigmas), tuple(points), boundaries, mu, notes
    )


def _point(
    observer: Observer, sigma: float, stable: bool, run: DigitalRun, clean: DigitalRun
) -> SweepPoint:
    m = run.metrics() if run.success else None
    noise = None
    if m is not None and clean.success:
        noise = tuple(float(v) for v in np.sqrt(np.mean((run.u - clean.u) ** 2, axis=1)))
    return SweepPoint(
        observer.name,
        float(sigma),
        observer.c if isinstance(observer, ChenObserver) else None,
        bool(stable),
        run.outcome,
        run.message,
        None if m is None else m.ss_max_error,
        None if m is None else m.rms_torque,
        None if m is None else m.peak_torque,
        noise,
        None if m is None else m.saturated_share,
    )


def sweep_sigmas(boundary: Boundary, points: int = 7, top: float = 0.5) -> tuple[float, ...]:
    """A default grid: geometric from 0.7 times the proposed ``sigma_min`` (unstable, to show
    the boundary) to ``top``; from ``1e-3`` when no boundary was found. (Above about 0.4 the
    paper's continuous design itself degrades: its slowest mode has a time constant of
    seconds, and the error reaches 1 rad at ``sigma = 0.6``.)

    Parameters
    ----------
    boundary : Boundary
        The proposed observer's ``sigma_min`` (:func:`~imdob.digital.linear.sigma_min`).
    points : int
    top : float

    Returns
    -------
    tuple of float
    """
    low = 0.7 * boundary.value if boundary.value else 1e-3
    return tuple(float(s) for s in np.geomspace(min(low, top / 2), top, points))


@dataclass(frozen=True, repr=False)
class MismatchStudy(Displayed):
    """Notch depth and simulated error against frequency mismatch. Build with
    :func:`mismatch_study`.

    Attributes
    ----------
    sigma : float
        The design simulated (``sigma`` stable at the rate).
    observers : tuple of Observer
        Every observer as studied: paired to ``sigma`` (:data:`PAIRINGS`; Chen's ``c = mu /
        sigma``) or at the scenario's parameters.
    settings : DigitalSettings
    frequencies : tuple of float
        The internal-model frequencies other than 0 (where a mismatch means something).
    grid : tuple of float
        Relative mismatches of the notch depths.
    depth : dict of str to tuple of tuple of float
        Per observer, ``depth[obs][i][k]`` at ``grid[i]`` and ``frequencies[k]`` [rad/(N m)]
        (``None`` when that discrete loop is unstable).
    mismatches : tuple of float
        Relative mismatches of the simulated runs.
    error : dict of str to tuple of float or None
        Per observer, the steady-state error ``max_j max |qd_j - q_j|`` over the second half
        [rad] (``None``: diverged).
    """

    sigma: float
    observers: tuple[Observer, ...]
    settings: DigitalSettings
    frequencies: tuple[float, ...]
    grid: tuple[float, ...]
    depth: dict[str, tuple[tuple[float | None, ...], ...]]
    mismatches: tuple[float, ...]
    error: dict[str, tuple[float | None, ...]]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (``chen_c``: the key from before observers were plug-ins)."""
        tables = {o.name: o.to_table() for o in self.observers}
        return {
            "sigma": self.sigma,
            "chen_c": tables.get("chen", {}).get("c"),
            "frequencies": list(self.frequencies),
            "grid": list(self.grid),
            "notch_depth": {k: [list(r) for r in v] for k, v in self.depth.items()},
            "mismatches": list(self.mismatches),
            "ss_max_error": {k: list(v) for k, v in self.error.items()},
            "window": "second half of the horizon",
        }

    def to_pandas(self) -> pd.DataFrame:
        """The simulated steady-state error [rad] as a :class:`pandas.DataFrame`: index the
        relative mismatch, one column per observer (NaN for a diverged run).
        """
        columns = {k: [np.nan if v is None else v for v in e] for k, e in self.error.items()}
        return data_frame(columns, self.mismatches, "mismatch")

    def _display(self) -> Display:
        worst = {
            k: "diverged" if None in e else f"{max(v for v in e if v is not None):.3g}"
            for k, e in self.error.items()
        }
        return f"frequency mismatch at sigma = {self.sigma:g}", [
            ("worst ss error [rad]", worst),
            ("mismatches", self.mismatches),
            ("frequencies [rad/s]", self.frequencies),
        ]

    def plot(self, ax: Axes | None = None, kind: str = "notch") -> Figure:
        """:func:`imdob.digital.figures.plot_mismatch` (``kind``: ``"notch"`` or ``"error"``)."""
        return figures.plot_mismatch(self, ax, kind)


def mismatch_study(
    scenario: Scenario,
    settings: DigitalSettings,
    sigma: float,
    *,
    loop: LinearLoop | None = None,
    grid: Sequence[float] | None = None,
    mismatches: Sequence[float] = DEFAULT_MISMATCHES,
    t_final: float | None = None,
) -> MismatchStudy:
    """Notch depth and simulated error for relative frequency mismatches (module docstring).

    Parameters
    ----------
    scenario : Scenario
    settings : DigitalSettings
        Rate, method, delay, sensors; its own ``frequency_mismatch`` is replaced.
    sigma : float
        The proposed observer's; the observers of :data:`PAIRINGS` are set to it (Chen's
        runs use the same bandwidth, ``c = mu / sigma``), the others keep the scenario's
        parameters.
    loop : LinearLoop, optional
        For the notch depths (default :meth:`LinearLoop.from_scenario`).
    grid : sequence of float, optional
        Mismatches of the notch depths (default 0 to 5 % in steps of 0.5 %).
    mismatches : sequence of float
        Mismatches of the simulated runs.
    t_final : float, optional
        Horizon of the runs.

    Returns
    -------
    MismatchStudy
    """
    loop = LinearLoop.from_scenario(scenario) if loop is None else loop
    loop = with_sigma(loop, sigma)
    observers = paired(
        loop.observers, sigma, float(internal_model_observer(loop).joint_gains(loop.n).max())
    )
    grid = tuple(np.linspace(0.0, 0.05, 11)) if grid is None else tuple(grid)
    omega = tuple(
        w for w in internal_model_observer(loop).internal_model.disturbance.frequencies if w > 0
    )
    depth: dict[str, tuple[tuple[float | None, ...], ...]] = {}
    for observer in observers:
        dl = DigitalLoop.from_settings(loop.with_observer(observer), settings, observer.name)
        if dl.stable:
            values = dl.notch_depths(np.outer(1.0 + np.array(grid), omega).ravel())
            depth[observer.name] = tuple(
                tuple(float(v) for v in row) for row in values.reshape(len(grid), len(omega))
            )
        else:  # no steady state to speak of
            depth[observer.name] = tuple((None,) * len(omega) for _ in grid)
    error: dict[str, list[float | None]] = {o.name: [] for o in observers}
    for m in mismatches:
        shifted = dataclasses.replace(settings, frequency_mismatch=(float(m),))
        for observer in observers:
            run = simulate_digital(scenario, shifted, observer, t_final=t_final)
            error[observer.name].append(max(run.metrics().ss_max_error) if run.success else None)
    return MismatchStudy(
        float(sigma),
        observers,
        settings,
        omega,
        tuple(float(g) for g in grid),
        depth,
        tuple(float(m) for m in mismatches),
        {k: tuple(v) for k, v in error.items()},
    )
