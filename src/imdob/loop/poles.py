"""Closed-loop state matrices of the linearised loop, their exact poles, and the admissible scale.

State matrices (:func:`closed_loop_matrix`), with the reference and ``tau_d`` at 0, assembled
from the observer's plug-in (:mod:`imdob.observer`), never from its name. In general from its
state-space form ``x' = A x + B_v q' + B_t tau``, ``d-hat = C x + D_v q'``
(:meth:`~imdob.observer.base.Observer.linear_system`) in physical time:

* the whole loop, states ``(q, q', x)``: ``tau = M-bar (-kp q - kd q') - d-hat``, ``q'' = M^-1
  tau``;
* ``tau_r`` frozen (the inner loop, whose return ratio is ``L``): ``tau = -d-hat``. An
  observer is blind to a constant rate (``H = h2 s^2``: ``d-hat`` has no DC gain from ``q'``),
  so in ``(q', x)`` every constant ``q'`` with ``x = V q'`` at rest (``A V + B_v = 0``, ``C V +
  D_v = 0``, :func:`rest_state`) is an equilibrium: ``n`` poles at 0 of the plant's velocity,
  which ``L`` does not contain (they cancel against the ``s`` of ``H / s``). They are removed
  exactly: in ``x~ = x - V q'`` the rate drops out, ``tau = -C x~`` and ``x~' = (A - (B_t - V
  M^-1) C) x~``, the minimal loop of ``L`` (for Chen's observer ``x~ = z + X q' = d-hat`` and
  the matrix is ``-X M^-1``, whose eigenvalues are those of ``1 + X M^-1 / s``).

Observers whose fast poles scale like ``1 / sigma`` give the loop as a singularly perturbed
system instead (:meth:`~imdob.observer.base.Observer.two_time_scale`): ``x' = A11 x + A12 z``,
``sigma z' = A21 x + A22 z`` with slow ``x = (q, q')`` and fast ``z``, every entry of ``A11 ..
A22`` of order one for any ``sigma``; with ``tau_r`` frozen the loop is ``sigma z' = A22 z``.
For the paper's observer ``z = (w, eta)``, ``w = (q' - zeta) / sigma`` (so ``tau_p-hat = mu w``)
and the scaled filter states ``eta`` (its ``sigma -> 0`` limit is ``A_psi``, eq. 14).

Poles (:func:`closed_loop_poles`). The eigenvalues of the stretched matrix ``[[sigma A11, sigma
A12], [A21, A22]]`` carry an absolute error ``~eps``, so the slow poles (``~ -5 sigma`` in ``p``)
lose all accuracy as ``sigma`` shrinks (a wrong sign at ``sigma = 1e-20``). For a two-time-scale
loop the fast manifold ``z = -Lm x`` is solved for exactly (Chang's transformation): ``A22 Lm =
A21 + sigma Lm (A11 - A12 Lm)``, by fixed-point iteration, converging like ``sigma^k``. Then the
state matrix is block triangular in ``(x, z + Lm x)`` and

    slow poles = eig(A11 - A12 Lm),      fast poles = eig(A22 + sigma Lm A12) / sigma,

both from well-scaled matrices (relative accuracy ``~1e-13`` from ``sigma = 1e-2`` down, against
80-digit eigenvalues in the tests). Where the iteration does not converge (``sigma`` near 0.1)
the plain eigenvalues are used; there they are accurate.

Admissible scale (:func:`inertia_scale`). The actual inertia is moved along the geodesic
``M_s = M-bar^(1/2) (M-bar^(-1/2) M M-bar^(-1/2))^s M-bar^(1/2)`` (the path of ``imdob lmi``'s
admissible scale: ``s = 0`` is the nominal arm, ``s = 1`` the actual one, every eigenvalue ``r``
of ``M-bar^-1 M`` becomes ``r^s``, and ``M_s`` stays positive definite). The admissible scale is
the first ``s`` at which a closed-loop pole reaches the imaginary axis: a scan, then bisection,
every tested ``s`` decided by :func:`closed_loop_poles`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from imdob._display import Display, Displayed
from imdob._json import finite_or_none
from imdob.errors import InputError
from imdob.loop import figures
from imdob.loop.linear import LinearLoop
from imdob.observer import Observer
from imdob.observer.base import LinearObserver
from imdob.robust.sets import geodesic

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: How the poles were computed (:attr:`ClosedLoopPoles.method`).
DECOUPLED = "two-time-scale decoupling"
EIGENVALUES = "eigenvalues of the state matrix"

#: Largest spread ``max r / min r`` of the inertia ratios along the path before a scan stops.
_SPREAD_LIMIT = 1e12


def closed_loop_matrix(
    loop: LinearLoop,
    observer: str | Observer = "proposed",
    *,
    outer: bool = True,
    time_scale: float = 1.0,
) -> np.ndarray:
    """The state matrix of the closed loop (module docstring), in the time unit ``time_scale``.

    Parameters
    ----------
    loop : LinearLoop
        The linearised loop.
    observer : str or Observer
        Which observer closes the inner loop (:meth:`LinearLoop.observer`).
    outer : bool
        ``True``: the whole loop (states ``q, q'`` and the observer's: ``w, eta`` for the
        paper's, Chen's ``z``); ``False``: ``tau_r`` frozen, the minimal loop of ``L`` (states
        ``w, eta``, or the observer's ``x~ = x - V q'``: Chen's ``d-hat``).
    time_scale : float
        ``t`` in ``A t``: ``1`` gives the poles in 1/s, ``sigma`` in ``p = sigma s``.

    Returns
    -------
    ndarray, shape (k, k)
    """
    obs = loop.observer(observer)
    tts = None if loop.lag is not None else obs.two_time_scale(loop)
    if tts is None:
        return time_scale * _physical_matrix(loop, obs.linear_system(loop), outer)
    k = time_scale / tts.epsilon
    if not outer:
        return k * tts.a22
    return np.block([[time_scale * tts.a11, time_scale * tts.a12], [k * tts.a21, k * tts.a22]])


def _physical_matrix(loop: LinearLoop, system: LinearObserver, outer: bool) -> np.ndarray:
    """The loop with the observer ``system`` in physical time (module docstring); behind an
    actuator lag (:attr:`LinearLoop.lag`) see :func:`_lagged_matrix`."""
    if loop.lag is not None:
        return _lagged_matrix(loop, system, outer)
    n, k = loop.n, system.A.shape[0]
    M_inv, Mb = np.linalg.inv(loop.M), loop.M_bar
    A, C = system.A, system.C
    B_v, B_t, D_v = system.B[:, :n], system.B[:, n:], system.D[:, :n]
    if not outer:
        return A - (B_t - rest_state(system) @ M_inv) @ C
    tau = np.hstack([-loop.kp * Mb, -loop.kd * Mb - D_v, -C])  # tau_r - d-hat on (q, q', x)
    rows = np.hstack([np.zeros((k, n)), B_v, A]) + B_t @ tau
    top = np.hstack([np.zeros((n, n)), np.eye(n), np.zeros((n, k))])
    return np.vstack([top, M_inv @ tau, rows])


def _lagged_matrix(loop: LinearLoop, system: LinearObserver, outer: bool) -> np.ndarray:
    """The loop behind the lag ``a' = (tau - a) / T_a``, ``M q'' = a``: ``n`` more states ``a``
    (the applied torque; the observer reads the commanded ``tau``).

    Whole loop, states ``(q, q', x, a)``. ``tau_r`` frozen (``tau = -d-hat``): in ``x~ = x - V
    q'`` (:func:`rest_state`) the rate drops out as without lag, ``tau = -C x~``, ``x~' = (A -
    B_t C) x~ - V M^-1 a``, ``a' = (-C x~ - a) / T_a``, states ``(x~, a)``.
    """
    n, k = loop.n, system.A.shape[0]
    M_inv, Mb = np.linalg.inv(loop.M), loop.M_bar
    rate = np.diag(1.0 / np.asarray(loop.lag))
    A, C = system.A, system.C
    B_v, B_t, D_v = system.B[:, :n], system.B[:, n:], system.D[:, :n]
    if not outer:
        V = rest_state(system)
        return np.block([[A - B_t @ C, -V @ M_inv], [-rate @ C, -rate]])
    zero, none = np.zeros((n, n)), np.zeros((n, k))
    tau = np.hstack([-loop.kp * Mb, -loop.kd * Mb - D_v, -C, zero])  # on (q, q', x, a)
    return np.vstack(
        [
            np.hstack([zero, np.eye(n), none, zero]),
            np.hstack([zero, zero, none, M_inv]),
            np.hstack([np.zeros((k, n)), B_v, A, np.zeros((k, n))]) + B_t @ tau,
            rate @ tau - np.hstack([zero, zero, none, rate]),
        ]
    )


def rest_state(system: LinearObserver) -> np.ndarray:
    """``V``, ``(k, n)``: the observer's state at rest under a constant rate, ``x = V q'``.

    ``A V + B_v = 0`` and ``C V + D_v = 0``: a constant ``q'`` with ``tau = 0`` is consistent
    with ``d = 0``, and an observer (``H = h2 s^2``) then estimates ``d-hat = 0``. It removes the
    plant's velocity poles from the loop of ``L`` (module docstring) and is the initial state of
    an observer that starts at rest (Chen's: ``z = -X q'``; the paper's: ``zeta = q'``,
    ``eta = 0``).

    Parameters
    ----------
    system : LinearObserver
        The observer at ``q*``.

    Returns
    -------
    ndarray, shape (k, n)

    Raises
    ------
    InputError
        No such state: the observer has a DC gain from ``q'`` to ``d-hat`` (it would estimate
        a disturbance in a loop at rest).
    """
    n = system.n
    lhs = np.vstack([system.A, system.C])
    rhs = -np.vstack([system.B[:, :n], system.D[:, :n]])
    V = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
    residual = float(np.linalg.norm(lhs @ V - rhs))
    # a consistent system is solved to rounding: far below 1e-10 of the products' size
    scale = np.linalg.norm(rhs) + np.linalg.norm(lhs) * np.linalg.norm(V)
    if not residual <= 1e-10 * scale:
        raise InputError.rule(
            "observer", "have a state at rest (d-hat = 0) under a constant rate", residual
        )
    return V


@dataclass(frozen=True, repr=False)
class ClosedLoopPoles(Displayed):
    """The poles of one closed loop [1/s] and how they were computed.

    Attributes
    ----------
    poles : ndarray
        All poles [1/s].
    method : str
        :data:`DECOUPLED` or :data:`EIGENVALUES`.
    """

    poles: np.ndarray
    method: str

    @property
    def max_real(self) -> float:
        """The largest real part [1/s]."""
        return float(self.poles.real.max())

    @property
    def stable(self) -> bool:
        """Every pole in the open left half-plane."""
        return self.max_real < 0

    @property
    def unstable(self) -> int:
        """Number of poles with ``Re >= 0``."""
        return int(np.count_nonzero(self.poles.real >= 0))

    def _display(self) -> Display:
        verdict = "stable" if self.stable else f"UNSTABLE ({self.unstable} poles Re >= 0)"
        return f"{self.poles.size} closed-loop poles", [
            ("verdict", verdict),
            ("max Re pole [1/s]", self.max_real),
            ("method", self.method),
        ]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (not the poles themselves).

        Returns
        -------
        dict
        """
        return {
            "stable": self.stable,
            "max_real_pole": self.max_real,
            "unstable_poles": self.unstable,
            "poles_method": self.method,
        }


def closed_loop_poles(
    loop: LinearLoop, observer: str | Observer = "proposed", *, outer: bool = True
) -> ClosedLoopPoles:
    """The closed-loop poles [1/s], accurate for every ``sigma`` (module docstring).

    Parameters
    ----------
    loop : LinearLoop
        The linearised loop.
    observer : str or Observer
        Which observer closes the inner loop (:meth:`LinearLoop.observer`).
    outer : bool
        ``True``: the whole loop; ``False``: ``tau_r`` frozen (the minimal loop of ``L``).

    Returns
    -------
    ClosedLoopPoles

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> loop = LinearLoop.from_scenario(load_scenario().replace_observer("proposed", sigma=1e-20))
    >>> p = closed_loop_poles(loop)
    >>> p.method, round(p.max_real, 6)        # the slow computed-torque poles, -5 +- 4.47j
    ('two-time-scale decoupling', -5.0)
    """
    obs = loop.observer(observer)
    tts = None if loop.lag is not None else obs.two_time_scale(loop)
    if tts is None:
        matrix = _physical_matrix(loop, obs.linear_system(loop), outer)
        return ClosedLoopPoles(np.linalg.eigvals(matrix), EIGENVALUES)
    a11, a12, a21, a22, sigma = tts.a11, tts.a12, tts.a21, tts.a22, tts.epsilon
    if not outer:
        return ClosedLoopPoles(np.linalg.eigvals(a22) / sigma, EIGENVALUES)
    manifold = _fast_manifold(a11, a12, a21, a22, sigma)
    if manifold is None:
        stretched = np.block([[sigma * a11, sigma * a12], [a21, a22]])
        return ClosedLoopPoles(np.linalg.eigvals(stretched) / sigma, EIGENVALUES)
    slow = np.linalg.eigvals(a11 - a12 @ manifold)
    fast = np.linalg.eigvals(a22 + sigma * manifold @ a12) / sigma
    return ClosedLoopPoles(np.concatenate([slow, fast]), DECOUPLED)


def _fast_manifold(
    a11: np.ndarray, a12: np.ndarray, a21: np.ndarray, a22: np.ndarray, sigma: float
) -> np.ndarray | None:
    """``Lm`` with ``A22 Lm = A21 + sigma Lm (A11 - A12 Lm)`` to rounding, or ``None``.

    Fixed-point iteration from ``A22^-1 A21``; accepted when the residual of the equation is
    below ``1e-12`` of its terms (the iteration stalls or diverges where ``sigma`` is too large
    for the slow and fast parts to separate, or ``A22`` is singular).
    """
    if np.linalg.cond(a22) > 1e12:
        return None
    manifold = np.linalg.solve(a22, a21)
    with np.errstate(over="ignore", invalid="ignore"):
        for _ in range(200):
            step = np.linalg.solve(a22, a21 + sigma * manifold @ (a11 - a12 @ manifold))
            change = np.linalg.norm(step - manifold)
            manifold = step
            if not change <= 1e-15 * np.linalg.norm(manifold):  # also NaN: diverged
                if not np.isfinite(change):
                    return None
                continue
            break
        residual = np.linalg.norm(a21 - a22 @ manifold + sigma * manifold @ (a11 - a12 @ manifold))
        scale = np.linalg.norm(a21) + np.linalg.norm(a22) * np.linalg.norm(manifold)
    return manifold if np.isfinite(scale) and residual <= 1e-12 * scale else None


@dataclass(frozen=True, repr=False)
class InertiaScale(Displayed):
    """How far the actual inertia may move from ``M-bar`` along the geodesic (module docstring)
    before the closed loop (one observer) has a pole in the closed right half-plane.

    Attributes
    ----------
    observer : str
        The observer of the loop.
    admissible : float or None
        Largest tested ``s`` with every closed-loop pole in ``Re < 0`` for all tested ``s`` up
        to it; ``None`` if not even the nominal arm (``s = 0``) is stable.
    inadmissible : float or None
        Smallest tested ``s`` with a pole in ``Re >= 0`` (within ``rtol`` of ``admissible``);
        ``None`` if every tested ``s`` up to ``s_max`` was stable.
    s_max : float
        End of the scan (shorter than asked where ``M_s`` becomes too ill-conditioned).
    actual_stable : bool
        The closed loop at ``s = 1`` (the actual arm) is stable.
    tested : tuple of (float, float)
        ``(s, max Re pole [1/s])`` of every evaluation, in increasing ``s``.
    rtol : float
        Relative width of the final bracket.
    """

    observer: str
    admissible: float | None
    inadmissible: float | None
    s_max: float
    actual_stable: bool
    tested: tuple[tuple[float, float], ...]
    rtol: float

    def _display(self) -> Display:
        return f"admissible inertia scale, {self.observer} loop", [
            ("admissible s", self.admissible),
            ("inadmissible s", self.inadmissible),
            ("actual arm (s = 1) stable", self.actual_stable),
            ("scan end s_max", self.s_max),
            ("evaluations", len(self.tested)),
        ]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary.

        Returns
        -------
        dict
        """
        return {
            "observer": self.observer,
            "admissible": self.admissible,
            "inadmissible": self.inadmissible,
            "s_max": self.s_max,
            "actual_stable": self.actual_stable,
            "rtol": self.rtol,
            "tested": [{"scale": s, "max_real_pole": finite_or_none(v)} for s, v in self.tested],
            "definition": "actual inertia M_s = M_bar^(1/2) (M_bar^(-1/2) M M_bar^(-1/2))^s "
            "M_bar^(1/2) at q*: s = 0 nominal, s = 1 actual; every closed-loop pole of the "
            "linear loop in Re < 0 for all tested scales below 'admissible'",
        }

    def plot(self, ax: Axes | None = None) -> Figure:
        """``max Re`` of the poles against ``s``: :func:`imdob.loop.figures.inertia_scale`.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Draw here; default a new figure.

        Returns
        -------
        matplotlib.figure.Figure
        """
        return figures.inertia_scale(self, ax=ax)


def inertia_scale(
    loop: LinearLoop,
    observer: str | Observer = "proposed",
    *,
    s_max: float = 64.0,
    rtol: float = 1e-6,
) -> InertiaScale:
    """The admissible scale of the inertia error of ``loop`` along the geodesic.

    Parameters
    ----------
    loop : LinearLoop
        The loop at ``s = 1`` (its ``M`` is the actual inertia).
    observer : str or Observer
        Which observer closes the inner loop (:meth:`LinearLoop.observer`).
    s_max : float
        End of the scan.
    rtol : float
        Relative width of the final bisection bracket.

    Returns
    -------
    InertiaScale

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> r = inertia_scale(LinearLoop.from_scenario(load_scenario()))
    >>> r.actual_stable, 5 < r.admissible < 20
    (True, True)
    """
    obs = loop.observer(observer)
    ratios = np.linalg.eigvals(np.linalg.solve(loop.M_bar, loop.M)).real
    spread = float(np.log(ratios.max() / ratios.min()))
    if spread > 0:
        s_max = min(s_max, float(np.log(_SPREAD_LIMIT)) / spread)
    seen: dict[float, float] = {}

    def max_real(s: float) -> float:
        if s not in seen:
            scaled = loop.with_inertia(geodesic(loop.M_bar, loop.M, s), f"{loop.label}, s = {s:g}")
            seen[s] = closed_loop_poles(scaled, obs).max_real
        return seen[s]

    grid = np.unique(np.concatenate([np.linspace(0.0, 2.0, 17), np.geomspace(2.0, 64.0, 21)]))
    grid = np.append(grid[grid < s_max], s_max)
    low: float | None = None
    high: float | None = None
    for s in (float(x) for x in grid):
        if max_real(s) >= 0:
            high = s
            break
        low = s
    if low is not None and high is not None:
        while high - low > rtol * high:
            mid = 0.5 * (low + high)
            low, high = (mid, high) if max_real(mid) < 0 else (low, mid)
    return InertiaScale(
        obs.name,
        low,
        high,
        float(s_max),
        max_real(1.0) < 0,
        tuple(sorted(seen.items())),
        rtol,
    )


__all__ = [
    "DECOUPLED",
    "EIGENVALUES",
    "ClosedLoopPoles",
    "InertiaScale",
    "closed_loop_matrix",
    "closed_loop_poles",
    "inertia_scale",
    "rest_state",
]
