"""Frequency-domain analysis of the linearised loop: one call, one frozen result.

:func:`loop_analysis` linearises the scenario's arm at ``q*`` (or takes one joint with a given
``m-bar``), and collects for every observer of the scenario (:attr:`Scenario.observers
<imdob.scenario.model.Scenario>`, results keyed by the observer's name)

* the verdict: the poles of the whole closed loop
  (:func:`~imdob.loop.poles.closed_loop_poles`, exact for every ``sigma``);
* the admissible scale of the inertia error of that loop, by bisection on those poles
  (:class:`~imdob.loop.poles.InertiaScale`): the answer for the coupled arm;
* structured frequency responses of every map (:class:`FrequencyResponses`);
* margins, Nyquist counts and per-row verdicts of ``L`` (and ``L_full``) per joint and
  loop-at-a-time (:class:`~imdob.loop.margins.Margins`), each Nyquist count a cross-check of the
  poles;
* notch depths of ``e / tau_d`` at the internal-model frequencies (:class:`NotchDepth`);
* the predicted steady-state error per disturbance sinusoid (:class:`SteadyStatePrediction`);

and for the paper's internal-model observer (``proposed``), whose design the analysis follows
(the frequency grid and the notch frequencies are its internal-model frequencies), the
admissible inertia ratio per joint of the decoupled fast loops, two ways
(:class:`~imdob.loop.fast.InertiaRatioLimit`; not sufficient for the coupled arm), the fast-pole
check against ``eig(A_psi)`` and the limit against ``mu / m-bar``: the fast loop is the limit of
that observer alone (:mod:`imdob.loop.fast`).

Nothing is recomputed for presentation: :meth:`LoopAnalysis.plot` draws from the stored data.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import control
import numpy as np
from scipy.optimize import linear_sum_assignment

from imdob._display import Display, Displayed, data_frame
from imdob._json import finite_or_none
from imdob.errors import InputError, require_positive
from imdob.loop import figures
from imdob.loop.blocks import closed_loop_system, loop_at_input_system
from imdob.loop.fast import (
    FastLoop,
    InertiaRatioCurve,
    InertiaRatioLimit,
    inertia_ratio_curve,
    inertia_ratio_limit,
)
from imdob.loop.linear import (
    LinearLoop,
    default_configuration,
    omega_range,
    validate_omega,
)
from imdob.loop.margins import Margins, loop_margins
from imdob.loop.poles import ClosedLoopPoles, InertiaScale, closed_loop_poles, inertia_scale
from imdob.loop.predict import (
    NotchDepth,
    SteadyStatePrediction,
    notch_depths,
    predict_steady_state,
)
from imdob.loop.time_response import LinearTimeResponse, linear_time_response
from imdob.loop.transfer import EXACT, loop_transfer_function
from imdob.observer import Observer
from imdob.observer.internal_model import InternalModelObserver
from imdob.scenario.resolution import check_resolution

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd
    from matplotlib.figure import Figure

    from imdob.scenario.model import Scenario

#: Relative offsets of the extra grid points placed on both sides of each notch.
_NOTCH_OFFSETS = np.geomspace(1e-8, 0.3, 25)

#: What the per-joint inertia-ratio limits and joint rows are about (text, JSON, report).
PER_JOINT_SCOPE = (
    "per joint: the decoupled diagonal (SISO) loop of each joint alone; not sufficient for the "
    "coupled arm, whose answer is the verdict and admissible scale of the coupled loop"
)


def default_omega(observer: InternalModelObserver, points: int = 600) -> np.ndarray:
    """Log grid from ``0.01`` (or a decade below the lowest ``w_k``) to ``100 / sigma`` rad/s
    (at most the top of :func:`~imdob.loop.linear.omega_range`), refined on both sides of each
    internal-model frequency (the notches themselves excluded).

    Parameters
    ----------
    observer : InternalModelObserver
        Its frequency set and ``sigma``.
    points : int
        Points of the log grid before the refinement.

    Returns
    -------
    ndarray
    """
    im = observer.internal_model
    w = [x for x in im.disturbance.frequencies if x > 0]
    low = min([0.01] + [x / 10 for x in w])
    grid = np.geomspace(low, min(100.0 / observer.sigma, omega_range(im.nu)[1]), points)
    extra = [x * (1 + s * _NOTCH_OFFSETS) for x in w for s in (-1, 1)]
    grid = np.unique(np.concatenate([grid, *extra]))
    return grid[~np.isin(grid, w)]


@dataclass(frozen=True, eq=False, repr=False)
class FrequencyResponses(Displayed):
    """Every map of :data:`imdob.loop.linear.MAPS` for each observer on one grid (structured).

    Attributes
    ----------
    omega : ndarray
        The grid [rad/s].
    data : dict
        ``data[observer name][name]``, shape ``(len(omega), n, n)``, in the loop's order.
    computed_torque : ndarray
        ``e / tau_d`` of computed torque alone on the grid, shape ``(len(omega), n, n)``.
    frequencies : tuple of float
        The internal-model frequencies (marked in figures).
    label : str
        The loop's label.
    """

    omega: np.ndarray
    data: dict[str, dict[str, np.ndarray]]
    computed_torque: np.ndarray
    frequencies: tuple[float, ...]
    label: str

    @property
    def n(self) -> int:
        """Size of the loop."""
        return int(self.computed_torque.shape[1])

    def _maps(self, observer: str | Observer) -> dict[str, np.ndarray]:
        """The maps of one observer (by name or instance), else a one-line error."""
        key = observer.name if isinstance(observer, Observer) else observer
        if not isinstance(key, str) or key not in self.data:
            raise InputError.rule("observer", f"be one of {', '.join(self.data)}", key)
        return self.data[key]

    def frd(self, observer: str | Observer, name: str) -> control.FrequencyResponseData:
        """One map as a :class:`control.FrequencyResponseData` (for python-control tools).

        Parameters
        ----------
        observer : str or Observer
            Which observer (its name).
        name : str
            A name of :data:`imdob.loop.linear.MAPS`.

        Returns
        -------
        control.FrequencyResponseData
        """
        maps = self._maps(observer)
        key = observer.name if isinstance(observer, Observer) else observer
        return control.frd(np.moveaxis(maps[name], 0, -1), self.omega, name=f"{name} ({key})")

    def singular_values(self, observer: str | Observer, name: str) -> np.ndarray:
        """Singular values, shape ``(len(omega), n)``, largest first (``inf`` rows at poles).

        Parameters
        ----------
        observer : str or Observer
            Which observer (its name).
        name : str
            A name of :data:`imdob.loop.linear.MAPS`.

        Returns
        -------
        ndarray
        """
        values = self._maps(observer)[name]
        finite = np.all(np.isfinite(values), axis=(1, 2))
        out = np.full((values.shape[0], self.n), np.inf)
        out[finite] = np.linalg.svd(values[finite], compute_uv=False)
        return out

    def to_dict(self) -> dict[str, Any]:
        """The grid and the peak singular values of the closed-loop maps, JSON-ready.

        Returns
        -------
        dict
        """
        return {
            "frequency_grid": {
                "points": int(self.omega.size),
                "min": float(self.omega[0]),
                "max": float(self.omega[-1]),
            },
            "peak_singular_values": {
                f"{name} ({obs})": float(np.max(self.singular_values(obs, name)[:, 0]))
                for obs in self.data
                for name in ("e/tau_d", "S_full", "tau/tau_d")
            },
        }

    def to_pandas(self) -> pd.DataFrame:
        """Every map on the grid as a :class:`pandas.DataFrame`, one complex column per entry:
        index ``omega`` [rad/s], columns ``(observer, map, output, input)`` (1-based joints;
        ``observer`` is ``ct`` for :attr:`computed_torque`, whose map is ``e/tau_d``).
        """
        maps = {**self.data, "ct": {"e/tau_d": self.computed_torque}}
        columns = {
            (obs, name, i + 1, j + 1): values[:, i, j]
            for obs, by_name in maps.items()
            for name, values in by_name.items()
            for i in range(self.n)
            for j in range(self.n)
        }
        return data_frame(columns, self.omega, "omega [rad/s]", ("observer", "map", "out", "in"))

    def _display(self) -> Display:
        return f"frequency responses of {self.label}", [
            ("observers", tuple(self.data)),
            (
                "grid",
                f"{self.omega.size} points, {self.omega[0]:.3g} to {self.omega[-1]:.3g} rad/s",
            ),
            ("maps", tuple(next(iter(self.data.values()), {}))),
        ]


@dataclass(frozen=True, eq=False)
class JointInertia:
    """One joint's actual ratio ``M_jj / M-bar_jj`` against its admissible limit.

    Attributes
    ----------
    joint : int
        0-based joint.
    m, m_bar : float
        Diagonal entries of ``M`` and ``M-bar`` at ``q*``.
    limit : InertiaRatioLimit
        The decoupled fast loop's limit (not sufficient for the coupled arm).
    """

    joint: int
    m: float
    m_bar: float
    limit: InertiaRatioLimit

    @property
    def ratio(self) -> float:
        """Actual ``m / m-bar``."""
        return self.m / self.m_bar

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready.

        Returns
        -------
        dict
        """
        return {
            "joint": self.joint + 1,
            "m": self.m,
            "m_bar": self.m_bar,
            "ratio": self.ratio,
            "inertia_margin": finite_or_none(self.limit.limit / self.ratio),
            **self.limit.to_dict(),
        }


@dataclass(frozen=True, eq=False, repr=False)
class LoopAnalysis(Displayed):
    """Everything :func:`loop_analysis` computed; :meth:`plot` draws, :meth:`to_dict` saves.

    Attributes
    ----------
    poles : dict of str to ClosedLoopPoles
        Per observer (by name, in the loop's order), the poles of the whole closed loop
        (coupled, or the SISO loop): the verdict.
    scale : dict of str to InertiaScale
        Per observer, the admissible scale of the inertia error of that loop.
    margins : dict of str to tuple of Margins
        ``"<observer> L"`` / ``"<observer> L_full"``: the joint rows (decoupled), then the
        loop-at-a-time rows of the coupled loop; every row has its own verdict from poles.
    """

    mode: str
    loop: LinearLoop
    joint_loops: tuple[LinearLoop, ...]
    responses: FrequencyResponses
    margins: dict[str, tuple[Margins, ...]]
    notches: tuple[NotchDepth, ...]
    predictions: dict[str, SteadyStatePrediction]
    inertia: tuple[JointInertia, ...]
    curve: InertiaRatioCurve
    a_psi_max_real: float
    fast_pole_error: float
    poles: dict[str, ClosedLoopPoles]
    scale: dict[str, InertiaScale]
    scenario_name: str
    seconds: float
    notes: tuple[str, ...] = field(default=())
    time_responses: dict[str, LinearTimeResponse] | None = None

    @property
    def closed_loop_max_real(self) -> dict[str, float]:
        """Per observer, the largest real part of the whole loop's poles [1/s]."""
        return {obs: p.max_real for obs, p in self.poles.items()}

    @property
    def stable(self) -> dict[str, bool]:
        """Per observer, the verdict: every pole of the whole loop in ``Re < 0``."""
        return {obs: p.stable for obs, p in self.poles.items()}

    def loop_rows(self, key: str) -> tuple[Margins, ...]:
        """The rows of ``margins[key]`` that close the analysed loop itself (not a joint alone).

        Parameters
        ----------
        key : str
            ``"<observer> L"`` or ``"<observer> L_full"``.

        Returns
        -------
        tuple of Margins
        """
        rows = self.margins[key]
        return rows[len(rows) - (self.loop.n if self.loop.n > 1 else 1) :]

    def nyquist_agrees(self, observer: str) -> bool | None:
        """Whether Nyquist's count on the whole loop (``L_full`` rows) agrees with its poles.

        Parameters
        ----------
        observer : str
            Which observer (its name).

        Returns
        -------
        bool or None
            ``None`` if a count is not determined.
        """
        found = [m.nyquist_agrees for m in self.loop_rows(f"{self._name(observer)} L_full")]
        return None if None in found else all(found)

    def _name(self, observer: str) -> str:
        """``observer`` if it is one of the analysed observers, else a one-line error."""
        if not isinstance(observer, str) or observer not in self.poles:
            raise InputError.rule("observer", f"be one of {', '.join(self.poles)}", observer)
        return observer

    @property
    def primary_margins(self) -> tuple[Margins, ...]:
        """Margins of the proposed observer's ``L`` (per joint and loop-at-a-time)."""
        return self.margins["proposed L"]

    @property
    def gain_margin(self) -> float:
        """The gain margin nearest to 1 (log scale) over the proposed ``L`` rows of the analysed
        loop (the coupled loop-at-a-time rows; the one row in SISO mode)."""
        gms = np.array([m.gain_margin for m in self.loop_rows("proposed L")])
        gms = gms[~np.isnan(gms)]  # NaN: not determined
        with np.errstate(divide="ignore"):
            return float(gms[np.argmin(np.abs(np.log(gms)))]) if gms.size else np.nan

    @property
    def phase_margin(self) -> float:
        """The smallest phase margin over the same rows as :attr:`gain_margin` [deg]."""
        return float(min(m.phase_margin for m in self.loop_rows("proposed L")))

    @property
    def inertia_ratio_limit(self) -> float:
        """The most restrictive admissible ``m / m-bar`` over the joints (decoupled loops)."""
        return float(min(j.limit.limit for j in self.inertia))

    @property
    def inertia_ratio_agreement(self) -> float:
        """Worst relative disagreement between the Nyquist and ``eig(A_psi)`` limits."""
        return float(max(j.limit.relative_agreement for j in self.inertia))

    def verdict(self, observer: str) -> dict[str, Any]:
        """The verdict of the whole loop with one observer, with its Nyquist cross-check.

        Parameters
        ----------
        observer : str
            Which observer (its name).

        Returns
        -------
        dict
            ``stable``, ``max_real_pole``, ``unstable_poles``, ``poles_method`` (the poles),
            ``nyquist_closed_loop_rhp_poles`` (``Z`` per ``L_full`` row) and ``nyquist_agrees``.
        """
        rows = self.loop_rows(f"{self._name(observer)} L_full")
        return {
            **self.poles[observer].to_dict(),
            "nyquist_closed_loop_rhp_poles": [m.closed_loop_rhp_poles for m in rows],
            "nyquist_agrees": self.nyquist_agrees(observer),
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the ``imdob loop --json`` object).

        Returns
        -------
        dict
        """
        return {
            "scenario": self.scenario_name,
            "mode": self.mode,
            **self.loop.to_dict(),
            "verdict": {obs: self.verdict(obs) for obs in self.poles},
            "admissible_scale": {obs: r.to_dict() for obs, r in self.scale.items()},
            "gain_margin": finite_or_none(self.gain_margin),
            "gain_margin_db": finite_or_none(20 * np.log10(self.gain_margin)),
            "phase_margin": finite_or_none(self.phase_margin),
            "margins": {k: [m.to_dict() for m in v] for k, v in self.margins.items()},
            "notch_depths": [d.to_dict() for d in self.notches],
            "predicted_steady_state_error": {k: p.to_dict() for k, p in self.predictions.items()},
            "inertia_ratio_limit": finite_or_none(self.inertia_ratio_limit),
            "inertia_ratio_agreement": finite_or_none(self.inertia_ratio_agreement),
            "inertia_ratio_scope": PER_JOINT_SCOPE,
            "inertia_ratio": [j.to_dict() for j in self.inertia],
            "a_psi_max_real_eig": self.a_psi_max_real,
            "closed_loop_max_real_pole": self.closed_loop_max_real,
            "closed_loop_stable": self.stable,
            "fast_pole_error": self.fast_pole_error,
            **self.responses.to_dict(),
            "linear_time_response": None
            if self.time_responses is None
            else {k: r.to_dict() for k, r in self.time_responses.items()},
            "notes": list(self.notes),
            "seconds": self.seconds,
        }

    def to_pandas(self) -> pd.DataFrame:
        """The frequency responses of every map: :meth:`FrequencyResponses.to_pandas`."""
        return self.responses.to_pandas()

    def _display(self) -> Display:
        verdict = ", ".join(
            f"{obs} {'stable' if p.stable else 'UNSTABLE'}" for obs, p in self.poles.items()
        )
        return f"{self.mode} loop of {self.scenario_name}, {self.loop.label}", [
            ("verdict (closed-loop poles)", verdict),
            ("max Re pole [1/s]", self.closed_loop_max_real),
            ("admissible inertia scale", {k: r.admissible for k, r in self.scale.items()}),
            ("gain margin (proposed L)", f"{self.gain_margin:.4g}"),
            ("phase margin (proposed L) [deg]", self.phase_margin),
            ("inertia ratio limit (per joint)", self.inertia_ratio_limit),
            ("seconds", self.seconds),
        ]

    def systems(self) -> dict[str, Any]:
        """The python-control models behind the numbers, by name.

        ``closed_loop <obs>`` (inputs ``qd, dqd, ddqd, tau_d``; outputs ``e, tau, q``),
        ``L <obs>`` / ``L_full <obs>`` (cut at the plant input), ``L(p) <obs> <loop>``
        (the SISO transfer functions in ``p = sigma s``, exact coefficients; for loops of at
        most two joints and the observers of :data:`~imdob.loop.transfer.EXACT`,
        :func:`~imdob.loop.transfer.loop_transfer_function`) and ``fast_loop`` (the proposed
        observer's ``sigma -> 0`` limit, poles = eig(A_psi)).

        Returns
        -------
        dict of str to control.InputOutputSystem
        """
        loop = self.loop
        out: dict[str, Any] = {}
        for obs in loop.observers:
            out[f"closed_loop {obs.name}"] = closed_loop_system(loop, obs)
            out[f"L {obs.name}"] = loop_at_input_system(loop, obs)
            out[f"L_full {obs.name}"] = loop_at_input_system(loop, obs, outer=True)
            exact = isinstance(obs, EXACT)  # transfer functions: n <= 2, exact formulas
            pairs: dict[int, list[int | None]] = {1: [None], 2: [0, 1]}
            joints = pairs.get(loop.n, []) if exact else []
            for j in joints:
                name = "SISO" if j is None else f"loop {j + 1} at a time"
                out[f"L(p) {obs.name} {name}"] = loop_transfer_function(loop, obs, joint=j)
        out["fast_loop"] = FastLoop.from_loop(loop, loop.internal_model_observer()).closed_loop()
        return out

    def plot(self) -> dict[str, Figure]:
        """The figures, by file stem: :func:`imdob.loop.figures.loop_figures`.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
        """
        return figures.loop_figures(self)


def loop_analysis(
    scenario: Scenario,
    configuration: Sequence[float] | None = None,
    *,
    m_bar: float | None = None,
    m: float | None = None,
    joint: int = 1,
    omega: Sequence[float] | None = None,
    curve_points: int = 41,
    time_domain: bool = False,
) -> LoopAnalysis:
    """Linearise, build every observer's loop and analyse them in the frequency domain.

    Parameters
    ----------
    scenario : Scenario
        From :func:`imdob.scenario.model.load_scenario`.
    configuration : sequence of float, optional
        ``q*`` [rad]; default :func:`~imdob.loop.linear.default_configuration` (the reference
        offsets for the paper's arm, the reference at ``t = 0`` for a URDF arm).
    m_bar : float, optional
        Analyse one joint (SISO) with model inertia ``m_bar`` [kg m^2] instead of the arm.
    m : float, optional
        Actual inertia of that joint; default ``m_bar`` times the scenario's actual/nominal
        ratio ``M_jj(q*) / M-bar_jj(q*)`` of joint ``joint`` (its relative inertia error).
    joint : int
        1-based joint whose disturbance (and default ratio) the SISO analysis uses.
    omega : sequence of float, optional
        Frequency grid [rad/s] (non-empty, positive, strictly increasing, inside
        :func:`~imdob.loop.linear.omega_range`); default :func:`default_omega`.
    curve_points : int
        Points of the ``mu / m-bar`` curve.
    time_domain : bool
        Also simulate the coupled linear loop over the scenario's horizon
        (:func:`imdob.loop.time_response.linear_time_response`, every observer; about 0.5 s
        each); its grid and horizon are checked first
        (:func:`imdob.scenario.resolution.check_resolution`).

    Returns
    -------
    LoopAnalysis

    Raises
    ------
    InputError
        Bad joint, inertias or frequency grid, or with ``time_domain`` a grid or horizon the
        time responses cannot resolve.

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> a = loop_analysis(load_scenario())
    >>> a.stable["proposed"], a.stable["chen"], a.inertia_ratio_agreement < 1e-6
    (True, True, True)
    """
    start = time.perf_counter()
    if time_domain:  # before any work
        for obs in scenario.observers:
            check_resolution(scenario, obs)
    coupled = LinearLoop.from_scenario(scenario, configuration)
    q_star = coupled.configuration
    if joint not in range(1, scenario.n + 1):
        raise InputError.rule("joint", f"be in 1..{scenario.n}", joint)
    if m_bar is None and m is not None:
        raise InputError.rule("m", "be given only together with m_bar", m)
    joint_loops: tuple[LinearLoop, ...]
    channels: tuple[int, ...]
    if m_bar is not None:
        m_bar = require_positive("m_bar", m_bar)
        j = joint - 1
        ratio = coupled.M[j, j] / coupled.M_bar[j, j]
        m_val = m_bar * ratio if m is None else require_positive("m", m)
        loop = LinearLoop.siso(
            m_val,
            m_bar,
            kp=scenario.kp,
            kd=scenario.kd,
            observers=coupled.observers,
            label=f"joint {joint} as SISO: m = {m_val:.4g}, m-bar = {m_bar:.4g}",
            configuration=q_star,
        )
        mode, joint_loops, channels = "siso", (loop,), (j,)
    else:
        loop, mode = coupled, "coupled"
        joint_loops = tuple(coupled.joint(i) for i in range(coupled.n))
        channels = tuple(range(coupled.n))
    proposed = loop.internal_model_observer()
    im = proposed.internal_model
    grid = default_omega(proposed) if omega is None else validate_omega(omega, nu=im.nu)
    s = 1j * grid
    responses = FrequencyResponses(
        grid,
        {obs.name: loop.response(s, obs) for obs in loop.observers},
        loop.computed_torque_error(s),
        im.disturbance.frequencies,
        loop.label,
    )
    margins: dict[str, tuple[Margins, ...]] = {}
    for obs in loop.observers:
        for outer, key in ((False, "L"), (True, "L_full")):
            found: list[Margins] = []
            if mode == "coupled":
                for jl in joint_loops:
                    found += loop_margins(jl, jl.observer(obs.name), outer=outer)
            found += loop_margins(loop, obs, outer=outer)
            margins[f"{obs.name} {key}"] = tuple(found)
    notches = notch_depths(loop, im.disturbance.frequencies)
    dist = [scenario.disturbance[c] for c in channels]
    ref = [scenario.reference[c] for c in channels]
    window = (scenario.t_final / 2, scenario.t_final)
    predictions = {
        obs.name: predict_steady_state(loop, obs, dist, ref, window=window, joints=channels)
        for obs in loop.observers
    }
    if mode == "coupled":
        for obs in loop.observers:
            for jl, c in zip(joint_loops, channels, strict=True):
                predictions[f"{obs.name} joint {c + 1} SISO"] = predict_steady_state(
                    jl,
                    jl.observer(obs.name),
                    [scenario.disturbance[c]],
                    [scenario.reference[c]],
                    window=window,
                    joints=(c,),
                )
    alpha = im.alpha
    inertia = tuple(
        JointInertia(
            c,
            float(jl.M[0, 0]),
            float(jl.M_bar[0, 0]),
            inertia_ratio_limit(proposed.for_joint(c).mu / jl.M_bar[0, 0], alpha),
        )
        for jl, c in zip(joint_loops, channels, strict=True)
    )
    eig_psi = FastLoop.from_loop(loop, proposed).poles()
    marks = [(f"joint {j.joint + 1}", j.limit.mu_over_m_bar, j.ratio) for j in inertia]
    xs = [mk[1] for mk in marks]
    lo, hi = min([0.5, *xs]) / 3, max([200.0, *xs]) * 3
    curve = inertia_ratio_curve(np.geomspace(lo, hi, curve_points), alpha, marks)
    poles = {obs.name: closed_loop_poles(loop, obs) for obs in loop.observers}
    notes = [
        "linearised at a fixed q*: gravity, Coriolis and the N-bar feed-forward are lumped "
        "into tau_d; the frequency-domain predictions cover the scenario's tau_d and qd only "
        "(not N along the path, nor the variation of M(q)); the time-domain option adds "
        "N(qd, qd') but still not M(q(t))",
        "verdicts from the closed-loop poles of the state-space loop (eta coordinates, slow "
        "and fast parts decoupled exactly); margins and Nyquist counts from the factored "
        "L = K / (1 - Q_chi) on the imaginary axis, the internal-model poles exact, as a "
        "cross-check; crossover frequencies in rad/s",
    ]
    if np.array_equal(loop.M, loop.M_bar):
        notes.append(
            "the actual inertia equals the model's at q* (no inertia error): scaling a zero "
            "error changes nothing, so the admissible scale is unbounded"
        )
    notes += [
        f"closed loop with the {obs} observer is UNSTABLE (max Re pole {p.max_real:.3g} 1/s): "
        "its steady-state predictions are meaningless"
        for obs, p in poles.items()
        if not p.stable
    ]
    notes += [f"{m.label}: {note}" for rows in margins.values() for m in rows for note in m.notes]
    return LoopAnalysis(
        mode=mode,
        loop=loop,
        joint_loops=joint_loops,
        responses=responses,
        margins=margins,
        notches=notches,
        predictions=predictions,
        inertia=inertia,
        curve=curve,
        a_psi_max_real=eig_psi.max_real,
        fast_pole_error=fast_pole_error(loop, proposed, poles[proposed.name]),
        poles=poles,
        scale={obs.name: inertia_scale(loop, obs) for obs in loop.observers},
        time_responses={
            obs.name: linear_time_response(scenario, obs, loop=coupled) for obs in loop.observers
        }
        if time_domain
        else None,
        scenario_name=str(getattr(scenario, "name", "")),
        seconds=time.perf_counter() - start,
        notes=tuple(notes),
    )


def fast_pole_error(
    loop: LinearLoop,
    observer: str | InternalModelObserver = "proposed",
    poles: ClosedLoopPoles | None = None,
) -> float:
    """``max |sigma lambda_fast - eig(A_psi)|`` after optimal matching (``O(sigma)``).

    Parameters
    ----------
    loop : LinearLoop
        The linearised loop.
    observer : str or InternalModelObserver
        The internal-model observer (:meth:`LinearLoop.internal_model_observer`; the fast loop
        is its limit).
    poles : ClosedLoopPoles, optional
        The loop's poles with that observer (default: computed).

    Returns
    -------
    float
        ``lambda_fast`` are the ``n (nu + 1)`` largest closed-loop poles of the exact linear
        loop (physical time).
    """
    obs = loop.internal_model_observer(observer)
    ref = FastLoop.from_loop(loop, obs).poles().poles
    found = closed_loop_poles(loop, obs) if poles is None else poles
    scaled = found.poles * obs.sigma
    fast = scaled[np.argsort(-np.abs(scaled))][: ref.size]
    cost = np.abs(fast[:, None] - ref[None, :])
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].max())


__all__ = [
    "PER_JOINT_SCOPE",
    "FrequencyResponses",
    "JointInertia",
    "LoopAnalysis",
    "NotchDepth",
    "SteadyStatePrediction",
    "default_configuration",
    "default_omega",
    "fast_pole_error",
    "loop_analysis",
    "predict_steady_state",
]
