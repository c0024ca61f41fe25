"""Margins, Nyquist counts and verdicts of the loops at the plant input, from ``L = K / a``.

Every loop of :class:`~imdob.loop.linear.LinearLoop` is ``L = K(s) / a(s)`` with a scalar ``a``
(:meth:`~imdob.loop.linear.LinearLoop.factors`, from the observer's plug-in): ``a = 1 - Q_chi``
in factored form for the proposed observer, ``a = s`` for Chen's. The poles of ``L`` on the
imaginary axis are the zeros of ``a`` there, which the plug-in names
(:meth:`~imdob.observer.base.Observer.axis_zeros`; checked to be exact), and ``0`` with the
outer loop closed. A one-joint loop gives one SISO row ``L = K / a``; an
``n x n`` loop gives the loop-at-a-time rows (loop ``i`` cut, the others ``r`` closed)

    L_i = (K_ii - K_ir (a I + K_rr)^-1 K_ri) / a,      1 + L_i = det(a I + K) / (a det(a I + K_rr))

(for ``n = 2``: ``L_i = (K_ii - K_ij K_ji / (a + K_jj)) / a``).

They are evaluated pointwise as ``L = N / D`` and never expanded into polynomials, so the
internal-model zeros of ``a`` (the poles of ``L`` at ``0`` and ``+-j w_k``) stay exact for every
``sigma``: the expanded polynomials of :mod:`imdob.loop.transfer` lose them (python-control's
margins and Nyquist counts on them go wrong below ``sigma ~ 1e-8`` for the paper's loop).

Nyquist count. ``1 + L`` is followed along the upper half of the D-contour: up the imaginary
axis with a half-circle detour to the right of each pole of ``L`` on it (radius ``1e-4`` of the
distance to the nearest other one), then along the quarter circle ``|s| = R`` back to the real
axis. The points are refined until the arguments of ``D`` and ``N + D`` change by less than
0.3 rad from one point to the next. By conjugate symmetry the clockwise encirclements of -1 by
the whole curve are ``-(change of arg (1 + L) along the half) / pi``. The open-loop poles in the
right half-plane are ``P = 0`` for a SISO row (the poles of ``K`` and of ``1 / a`` lie in
``Re <= 0`` for a stable observer) and, for ``L_i``, the zeros of ``det(a I + K_rr)`` there:
the right half-plane poles of the other loops closed without loop ``i``, counted the same way
from ``1 + L_r = det(a I + K_rr) / a^(n-1)`` (``L_jj = K_jj / a`` for ``n = 2``; the numerator
``det(a I + K_rr) - a^(n-1)`` is summed from the principal minors of ``K_rr``, without
cancellation); the closed loop then has ``Z = N + P`` poles in the right half-plane.

Margins, in python-control's conventions, from the points on the axis: phase crossovers
(``Im L = 0`` with ``Re L < 0``; gain margin ``1 / |L|``) and gain crossovers (``|L| = 1``; phase
margin ``arg L + 180 deg``), bracketed by sign changes and refined by Brent's method; the
stability margin is the smallest local minimum of ``|1 + L|``, refined the same way on its
derivative.

The verdict of a row is not Nyquist's: it is :func:`imdob.loop.poles.closed_loop_poles` of the
loop the row closes (``closed_loop``); the Nyquist count is a cross-check, and whether it agrees
is part of the row (``nyquist_agrees``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import brentq

from imdob._display import Display, Displayed
from imdob._json import finite_or_none
from imdob.errors import InputError
from imdob.loop import figures
from imdob.loop.linear import LinearLoop
from imdob.loop.poles import ClosedLoopPoles, closed_loop_poles
from imdob.observer import Observer

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: Largest change of an argument between neighbouring contour points [rad].
_MAX_TURN = 0.3
#: Largest change of ``log |L|`` between neighbouring points on the axis.
_MAX_LOG_STEP = 0.5
#: Initial points per decade of the axis.
_PER_DECADE = 60
#: Relative radius of the detours around poles on the imaginary axis.
_DETOUR = 1e-4
_MAX_POINTS = 200_000


@dataclass(frozen=True, eq=False)
class LoopFunction:
    """A SISO loop transfer function ``L = N / D`` given pointwise, with what a Nyquist count needs.

    Parameters
    ----------
    label : str
        Short description.
    factors : callable
        ``s -> (N, D)`` for a 1-D array of complex ``s``.
    axis_poles : tuple of float
        The ``w >= 0`` with a pole of ``L`` at ``j w`` (exact; the contour detours around them).
        No other pole may lie on the imaginary axis.
    band : (float, float)
        Frequencies between which every crossover lies (``L`` is monotone in phase outside).
    """

    label: str
    factors: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
    axis_poles: tuple[float, ...]
    band: tuple[float, float]

    def __call__(self, s: np.ndarray | complex) -> np.ndarray:
        """``L(s)``."""
        N, D = self.factors(np.atleast_1d(np.asarray(s, dtype=complex)).ravel())
        with np.errstate(divide="ignore", invalid="ignore"):
            return N / D


def _band(loop: LinearLoop, observer: Observer) -> tuple[float, float]:
    """Three decades beyond the slowest and fastest dynamics of the loop [rad/s]: the outer
    loop's rates, the frequencies the observer models (its axis zeros), and the magnitudes of
    the observer's own poles and of the inner loop's."""
    speeds = [np.sqrt(loop.kp), loop.kd, loop.kp / loop.kd]
    speeds += [w for w in observer.axis_zeros() if w > 0]
    rates = np.abs(
        np.concatenate(
            [
                np.linalg.eigvals(observer.linear_system(loop).A),
                closed_loop_poles(loop, observer, outer=False).poles,
            ]
        )
    )
    speeds += rates[rates > 0].tolist()
    return 1e-3 * min(speeds), 1e3 * max(speeds)


def _axis_poles(loop: LinearLoop, observer: Observer, outer: bool) -> tuple[float, ...]:
    """Poles of ``L`` on the imaginary axis: the zeros of ``a``, and ``0`` with ``outer``."""
    zeros = tuple(float(w) for w in observer.axis_zeros())
    a = observer.frequency_terms(loop, 1j * np.array(zeros))["a"].ravel()
    if np.any(a != 0):
        raise InputError.rule(
            f"{observer.name} axis_zeros", "be exact zeros of a(j w)", [float(w) for w in zeros]
        )
    return tuple(sorted(set(zeros) | ({0.0} if outer else set())))


def loop_function(
    loop: LinearLoop,
    observer: str | Observer = "proposed",
    *,
    joint: int | None = None,
    others: bool = False,
    outer: bool = False,
) -> LoopFunction:
    """The SISO loop of a one-joint loop, or a loop-at-a-time ``L_i`` of an ``n x n`` loop.

    Parameters
    ----------
    loop : LinearLoop
        The linearised loop.
    observer : str or Observer
        Which observer closes the inner loop (:meth:`LinearLoop.observer`).
    joint : int, optional
        0-based ``i`` of ``L_i`` (required when ``loop.n > 1``).
    others : bool
        Instead of ``L_i``, the loops other than ``i`` closed together with loop ``i`` open,
        ``1 + L_r = det(a I + K_rr) / a^(n-1)`` (for ``n = 2`` the diagonal entry
        ``L_jj = K_jj / a``): its closed-loop right-half-plane poles are the open-loop ones of
        ``L_i``.
    outer : bool
        ``False``: ``tau_r`` frozen (``L``); ``True``: the computed-torque loop closed too
        (``L_full``).

    Returns
    -------
    LoopFunction
    """
    obs = loop.observer(observer)
    kind = "L_full" if outer else "L"
    n = loop.n
    if n == 1:
        i, rest = 0, np.zeros(0, dtype=int)
        where = loop.label
    elif joint in range(n):
        i, rest = int(joint), np.array([k for k in range(n) if k != joint])
        where = f"{loop.label}, " + (
            f"loops other than {i + 1} closed" if others else f"loop {i + 1} at a time"
        )
    else:
        raise InputError.rule(
            "joint", f"be a 0-based joint in 0..{n - 1} for the coupled loop-at-a-time", joint
        )

    def factors(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a, K = loop.factors(s, obs, outer=outer)
        if others:
            return _minor_sum(K[:, rest[:, None], rest], a), a**rest.size
        if not rest.size:
            return K[:, i, i], a
        closed = K[:, rest[:, None], rest] + a[:, None, None] * np.eye(rest.size)
        through = np.linalg.solve(closed, K[:, rest, i][:, :, None])[:, :, 0]
        return K[:, i, i] - np.einsum("kr,kr->k", K[:, i, rest], through), a

    return LoopFunction(
        f"{kind} {obs.name}: {where}",
        factors,
        _axis_poles(loop, obs, outer),
        _band(loop, obs),
    )


def _minor_sum(K: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``det(a I + K) - a^m`` for ``(N, m, m)`` matrices ``K``, without the cancellation.

    ``det(a I + K) = sum_k E_k a^(m - k)`` with ``E_k`` the sums of the ``k x k`` principal
    minors, the elementary symmetric polynomials of the eigenvalues of ``K``; the sum starts at
    ``k = 1`` (``K_jj`` itself for ``m = 1``).
    """
    m = K.shape[1]
    lam = np.linalg.eigvals(K)
    E = np.zeros((m + 1, K.shape[0]), dtype=complex)
    E[0] = 1.0
    for x in lam.T:  # E_k <- E_k + x E_(k-1), highest k first
        E[1:] = E[1:] + x * E[:-1]
    return sum(E[k] * a ** (m - k) for k in range(1, m + 1))


@dataclass(frozen=True, eq=False)
class NyquistCurve:
    """``L`` along the upper half of the D-contour and the clockwise encirclements of -1.

    Attributes
    ----------
    s : ndarray
        Contour points, from the real axis up to ``j R`` (with detours) and back to ``R``.
    response : ndarray
        ``L(s)`` (the ``w < 0`` half is its complex conjugate).
    count : int or None
        Clockwise encirclements of -1 by the whole curve; ``None`` if not determined.
    note : str
        Why the count is not determined (empty otherwise).
    """

    s: np.ndarray
    response: np.ndarray
    count: int | None
    note: str = ""


@dataclass(frozen=True)
class _Piece:
    """One piece of the upper half contour, ``t`` in [0, 1] -> ``s`` (:meth:`points`).

    ``line``: ``j t a`` (from 0, when 0 is no pole); ``origin``: ``a e^{j t pi / 2}`` (detour
    around a pole at 0); ``axis``: ``j a (b / a)^t``; ``detour``: ``j a + b e^{j pi (t - 1/2)}``
    (around the pole ``j a``, radius ``b``); ``outer``: ``a e^{j pi (1 - t) / 2}``.
    """

    kind: str
    a: float
    b: float = 0.0

    def points(self, t: np.ndarray) -> np.ndarray:
        a, b = self.a, self.b
        if self.kind == "line":
            return 1j * a * t
        if self.kind == "origin":
            return a * np.exp(0.5j * np.pi * t)
        if self.kind == "axis":
            return 1j * a * (b / a) ** t
        if self.kind == "detour":
            return 1j * a + b * np.exp(1j * np.pi * (t - 0.5))
        return a * np.exp(0.5j * np.pi * (1 - t))

    def initial(self) -> np.ndarray:
        count = 13
        if self.kind == "axis":
            count = max(8, int(np.ceil(_PER_DECADE * np.log10(self.b / self.a))))
        return np.linspace(0.0, 1.0, count)


def _pieces(L: LoopFunction) -> list[_Piece]:
    """The upper half D-contour of ``L``: detours of radius :data:`_DETOUR` times the distance
    to the nearest other pole on the axis (or to 0), the outer circle at the top of the band."""
    lo, hi = L.band
    poles = sorted(L.axis_poles)
    marks = np.array([*poles, hi])
    radius = {}
    for k, w in enumerate(poles):
        near = [marks[k + 1] - w] + ([w - marks[k - 1]] if k else []) + ([w] if w > 0 else [])
        radius[w] = _DETOUR * min(near) if w > 0 else min(lo, _DETOUR * min(near))
    if poles and poles[0] == 0.0:
        start = radius[0.0]
        pieces = [_Piece("origin", start)]
    else:
        start = lo
        pieces = [_Piece("line", start)]
    for w in poles:
        if w > 0:
            pieces += [_Piece("axis", start, w - radius[w]), _Piece("detour", w, radius[w])]
            start = w + radius[w]
    return [*pieces, _Piece("axis", start, hi), _Piece("outer", hi)]


def _wrapped(x: np.ndarray) -> np.ndarray:
    """Differences of ``arg x`` between neighbours, in ``(-pi, pi]``."""
    d = np.diff(np.angle(x))
    return (d + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True, eq=False)
class _Contour:
    """The refined contour: per piece the points ``s`` and ``N``, ``D`` there."""

    pieces: tuple[_Piece, ...]
    s: tuple[np.ndarray, ...]
    N: tuple[np.ndarray, ...]
    D: tuple[np.ndarray, ...]
    note: str

    def axis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(w, N, D, piece)`` on the imaginary axis (``line`` and ``axis`` pieces)."""
        keep = [k for k, p in enumerate(self.pieces) if p.kind in ("line", "axis")]
        return (
            np.concatenate([self.s[k].imag for k in keep]),
            np.concatenate([self.N[k] for k in keep]),
            np.concatenate([self.D[k] for k in keep]),
            np.concatenate([np.full(self.s[k].size, k) for k in keep]),
        )


def _contour(L: LoopFunction) -> _Contour:
    """Refine every piece until the arguments of ``D`` and ``N + D`` (and, on the axis,
    ``log |L|``) change by less than :data:`_MAX_TURN` (:data:`_MAX_LOG_STEP`) per step."""
    pieces = _pieces(L)
    ts = [p.initial() for p in pieces]
    N: list[np.ndarray] = [np.empty(0, complex) for _ in pieces]
    D: list[np.ndarray] = [np.empty(0, complex) for _ in pieces]
    todo = [(k, t) for k, t in enumerate(ts)]
    ts = [np.empty(0) for _ in pieces]
    note = "the contour did not resolve"
    for _ in range(60):
        points = np.concatenate([pieces[k].points(t) for k, t in todo])
        with np.errstate(all="ignore"):
            n_new, d_new = L.factors(points)
        offset = 0
        for k, t in todo:
            t_all = np.concatenate([ts[k], t])
            order = np.argsort(t_all, kind="stable")
            ts[k] = t_all[order]
            N[k] = np.concatenate([N[k], n_new[offset : offset + t.size]])[order]
            D[k] = np.concatenate([D[k], d_new[offset : offset + t.size]])[order]
            offset += t.size
        if not all(np.all(np.isfinite(x)) for x in (*N, *D)):
            note = "L is not representable in double precision on the contour"
            break
        todo = []
        for k, piece in enumerate(pieces):
            bad = np.abs(_wrapped(D[k])) > _MAX_TURN
            bad |= np.abs(_wrapped(N[k] + D[k])) > _MAX_TURN
            if piece.kind == "axis":
                with np.errstate(divide="ignore", invalid="ignore"):
                    step = np.abs(np.diff(np.log(np.abs(N[k])) - np.log(np.abs(D[k]))))
                bad |= step > _MAX_LOG_STEP
            if np.any(bad):
                todo.append((k, 0.5 * (ts[k][:-1][bad] + ts[k][1:][bad])))
        if not todo:
            note = ""
            break
        if sum(t.size for t in ts) + sum(t.size for _, t in todo) > _MAX_POINTS:
            note = f"the contour needs more than {_MAX_POINTS} points"
            break
    s = tuple(p.points(t) for p, t in zip(pieces, ts, strict=True))
    return _Contour(tuple(pieces), s, tuple(N), tuple(D), note)


def _count(contour: _Contour) -> int | None:
    """Clockwise encirclements of -1 by ``L`` over the whole D-contour (``None``: unresolved)."""
    if contour.note:
        return None
    N, D = np.concatenate(contour.N), np.concatenate(contour.D)
    turn = float(np.sum(_wrapped(N + D)) - np.sum(_wrapped(D)))  # arg (1 + L), upper half
    half_turns = turn / np.pi
    if abs(half_turns - round(half_turns)) > 0.05:
        return None
    return -round(half_turns)


@dataclass(frozen=True, eq=False, repr=False)
class Margins(Displayed):
    """Margins, Nyquist count and verdict of one SISO loop (python-control's conventions).

    ``gain_margin`` is the factor by which the loop gain can be multiplied before the Nyquist
    curve reaches -1, the crossing nearest to 1 on a log scale (python-control's choice). Below
    1 it is a gain *reduction* margin: for ``L ~ m-bar / m`` the actual inertia may grow by
    ``1 / gain_margin_lower``. Frequencies are in rad/s (in ``p`` for the fast loop).

    Attributes
    ----------
    stable : bool
        The verdict: every pole of ``closed_loop`` (the loop this row closes) in ``Re < 0``,
        from :func:`imdob.loop.poles.closed_loop_poles`.
    max_real_pole, unstable_poles : float, int
        The largest real part of those poles [1/s] and how many have ``Re >= 0``.
    nyquist_count, open_loop_rhp_poles, closed_loop_rhp_poles : int or None
        Clockwise encirclements ``N`` of -1, open-loop poles ``P`` in the right half-plane and
        ``Z = N + P``; ``None`` where the count is not determined (``nyquist.note`` says why).
    nyquist : NyquistCurve
        The curve (for plots).
    """

    label: str
    gain_margin: float
    gain_margin_lower: float
    gain_margin_upper: float
    phase_crossover: float
    phase_margin: float
    gain_crossover: float
    stability_margin: float
    stability_margin_frequency: float
    nyquist_count: int | None
    open_loop_rhp_poles: int | None
    closed_loop_rhp_poles: int | None
    stable: bool
    max_real_pole: float
    unstable_poles: int
    poles_method: str
    closed_loop: str
    nyquist: NyquistCurve
    notes: tuple[str, ...] = ()

    @property
    def gain_margin_db(self) -> float:
        """``20 log10(gain_margin)``."""
        with np.errstate(divide="ignore"):
            return float(20 * np.log10(self.gain_margin))

    @property
    def nyquist_stable(self) -> bool | None:
        """Nyquist's answer, ``Z = 0``; ``None`` if the count is not determined."""
        return None if self.closed_loop_rhp_poles is None else self.closed_loop_rhp_poles == 0

    @property
    def nyquist_agrees(self) -> bool | None:
        """``Z`` equals the number of closed-loop poles in ``Re >= 0``; ``None``: no count."""
        if self.closed_loop_rhp_poles is None:
            return None
        return self.closed_loop_rhp_poles == self.unstable_poles

    def _display(self) -> Display:
        verdict = "stable" if self.stable else f"UNSTABLE ({self.unstable_poles} poles Re >= 0)"
        return f"margins of {self.label}", [
            ("verdict (closed-loop poles)", verdict),
            ("gain margin", f"{self.gain_margin:.4g} ({self.gain_margin_db:.3g} dB)"),
            ("phase margin [deg]", self.phase_margin),
            ("stability margin", self.stability_margin),
            ("Nyquist Z = N + P", self.closed_loop_rhp_poles),
            ("closes", self.closed_loop),
        ]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready numbers (``None`` for an infinite margin or an undetermined count).

        Returns
        -------
        dict
        """
        fin = finite_or_none
        return {
            "label": self.label,
            "gain_margin": fin(self.gain_margin),
            "gain_margin_db": fin(self.gain_margin_db),
            "gain_margin_lower": fin(self.gain_margin_lower),
            "gain_margin_upper": fin(self.gain_margin_upper),
            "phase_crossover": fin(self.phase_crossover),
            "phase_margin": fin(self.phase_margin),
            "gain_crossover": fin(self.gain_crossover),
            "stability_margin": fin(self.stability_margin),
            "stability_margin_frequency": fin(self.stability_margin_frequency),
            "nyquist_count": self.nyquist_count,
            "open_loop_rhp_poles": self.open_loop_rhp_poles,
            "closed_loop_rhp_poles": self.closed_loop_rhp_poles,
            "stable": self.stable,
            "max_real_pole": self.max_real_pole,
            "unstable_poles": self.unstable_poles,
            "poles_method": self.poles_method,
            "closed_loop": self.closed_loop,
            "nyquist_stable": self.nyquist_stable,
            "nyquist_agrees": self.nyquist_agrees,
            "notes": list(self.notes),
        }

    def plot(self, ax: Axes | None = None) -> Figure:
        """The Nyquist curve with margins and verdict: :func:`imdob.loop.figures.nyquist`.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Draw here; default a new figure.

        Returns
        -------
        matplotlib.figure.Figure
        """
        return figures.nyquist(self, ax=ax)


def _root(f: Callable[[float], float], a: float, b: float) -> float:
    """The sign change of ``f`` in ``[a, b]`` by Brent's method (to 1e-13 relative), or the
    end where ``|f|`` is smaller if rounding in ``f`` keeps it from converging."""
    try:
        return float(brentq(f, a, b, xtol=1e-300, rtol=1e-13, maxiter=200))
    except RuntimeError:
        return a if abs(f(a)) <= abs(f(b)) else b


def _at(L: LoopFunction, w: float) -> tuple[complex, complex]:
    """``(N, D)`` at ``s = j w``."""
    n, d = L.factors(np.array([1j * w]))
    return complex(n[0]), complex(d[0])


def _crossings(
    L: LoopFunction, contour: _Contour
) -> tuple[list[tuple[float, complex]], list[tuple[float, complex]]]:
    """Phase crossovers ``(w, L)`` on the negative real axis and gain crossovers ``(w, L)``
    along the axis pieces of the contour."""
    w, N, D, piece = contour.axis()

    def phase(x: float) -> float:  # sin(arg L)
        n, d = _at(L, x)
        z = n * np.conj(d)
        return z.imag / abs(z)

    def gain(x: float) -> float:  # log |L|
        n, d = _at(L, x)
        return float(np.log(abs(n)) - np.log(abs(d)))

    same = piece[1:] == piece[:-1]
    z = N * np.conj(D)
    with np.errstate(divide="ignore", invalid="ignore"):
        sin = z.imag / np.abs(z)
        log_gain = np.log(np.abs(N)) - np.log(np.abs(D))
    phase_cross, gain_cross = [], []
    for k in np.flatnonzero(same & (np.sign(sin[1:]) * np.sign(sin[:-1]) < 0)):
        n, d = _at(L, x := _root(phase, w[k], w[k + 1]))
        if (n * np.conj(d)).real < 0:
            phase_cross.append((x, n / d))
    for k in np.flatnonzero(same & (np.sign(log_gain[1:]) * np.sign(log_gain[:-1]) < 0)):
        n, d = _at(L, x := _root(gain, w[k], w[k + 1]))
        gain_cross.append((x, n / d))
    return phase_cross, gain_cross


def _stability_margin(L: LoopFunction, contour: _Contour) -> tuple[float, float]:
    """``(|1 + L|, w)`` at the smallest local minimum of ``|1 + L(j w)|`` (python-control's
    definition; ``(inf, nan)`` if there is none): sign changes of its slope on the axis points,
    refined by Brent's method."""
    w, _, _, piece = contour.axis()
    positive = w > 0  # a start on the real axis, where the slope is 0 by symmetry
    w, piece = w[positive], piece[positive]

    def slope(x: np.ndarray | float) -> np.ndarray:  # d |1 + L(j w)|^2 / dw, central difference
        x = np.atleast_1d(np.asarray(x, dtype=float))
        h = 1e-6 * x
        n, d = L.factors(1j * np.concatenate([x, x + h, x - h]))
        with np.errstate(over="ignore", invalid="ignore"):  # |L| -> inf at a pole: NaN, no minimum
            value = (n / d).reshape(3, -1)
            return (np.conj(1 + value[0]) * (value[1] - value[2])).real / h

    rising = slope(w) > 0
    best = (np.inf, np.nan)
    for k in np.flatnonzero((piece[1:] == piece[:-1]) & ~rising[:-1] & rising[1:]):
        x = _root(lambda u: float(slope(u)[0]), w[k], w[k + 1])
        n, d = _at(L, x)
        best = min(best, (abs(n + d) / abs(d), x))
    return best


def margins(
    L: LoopFunction,
    poles: ClosedLoopPoles,
    *,
    open_loop_rhp_poles: int | None = 0,
    closed_loop: str = "",
) -> Margins:
    """Margins and Nyquist count of ``L``; the verdict from the closed loop's ``poles``.

    Parameters
    ----------
    L : LoopFunction
        The loop.
    poles : ClosedLoopPoles
        Poles of the loop that ``1 + L = 0`` closes (the verdict).
    open_loop_rhp_poles : int or None
        ``P``: poles of ``L`` in the open right half-plane (``None``: not known).
    closed_loop : str
        Which loop ``poles`` belong to (for the reader).

    Returns
    -------
    Margins
    """
    contour = _contour(L)
    count = _count(contour)
    notes = [f"Nyquist count not determined: {contour.note}"] if contour.note else []
    nan = float("nan")
    gm = gm_low = wpc = pm = wgc = sm = wsm = nan
    gm_up = nan
    if not contour.note:
        phase_cross, gain_cross = _crossings(L, contour)
        sm, wsm = _stability_margin(L, contour)
        gms = np.array([1 / abs(v) for _, v in phase_cross])
        lower, upper = gms[gms < 1], gms[gms > 1]
        gm_low = float(lower.max()) if lower.size else 0.0
        gm_up = float(upper.min()) if upper.size else np.inf
        gm, wpc = np.inf, nan
        if gms.size:
            k = int(np.argmin(np.abs(np.log(gms))))
            gm, wpc = float(gms[k]), phase_cross[k][0]
        pm, wgc = np.inf, nan
        if gain_cross:
            pms = np.remainder([np.angle(v, deg=True) for _, v in gain_cross], 360.0) - 180.0
            k = int(np.argmin(np.abs(pms)))
            pm, wgc = float(pms[k]), gain_cross[k][0]
    Z = None if count is None or open_loop_rhp_poles is None else count + open_loop_rhp_poles
    if Z is not None and poles.unstable != Z:
        notes.append(
            f"Nyquist count Z = N + P = {Z} disagrees with the closed-loop poles ({poles.unstable} "
            f"in Re >= 0, max Re {poles.max_real:.3g} 1/s); the verdict is the poles'"
        )
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # |L| beyond 1e308
        response = np.concatenate(contour.N) / np.concatenate(contour.D)
    return Margins(
        label=L.label,
        gain_margin=gm,
        gain_margin_lower=gm_low,
        gain_margin_upper=gm_up,
        phase_crossover=wpc,
        phase_margin=pm,
        gain_crossover=wgc,
        stability_margin=sm,
        stability_margin_frequency=wsm,
        nyquist_count=count,
        open_loop_rhp_poles=open_loop_rhp_poles,
        closed_loop_rhp_poles=Z,
        stable=poles.stable,
        max_real_pole=poles.max_real,
        unstable_poles=poles.unstable,
        poles_method=poles.method,
        closed_loop=closed_loop,
        nyquist=NyquistCurve(np.concatenate(contour.s), response, count, contour.note),
        notes=tuple(notes),
    )


def loop_margins(
    loop: LinearLoop, observer: str | Observer = "proposed", *, outer: bool = False
) -> tuple[Margins, ...]:
    """Margins and verdicts of the SISO loop, or of each loop-at-a-time of an ``n x n`` loop.

    Parameters
    ----------
    loop : LinearLoop
        The linearised loop (one joint, or the coupled arm).
    observer : str or Observer
        Which observer closes the inner loop (:meth:`LinearLoop.observer`).
    outer : bool
        ``False``: ``tau_r`` frozen (``L``, the inner loop); ``True``: the whole loop
        (``L_full``).

    Returns
    -------
    tuple of Margins
        One row per loop-at-a-time (one for a SISO loop); every row's verdict is that of the
        same closed loop, ``loop`` with both loops closed.
    """
    observer = loop.observer(observer)
    poles = closed_loop_poles(loop, observer, outer=outer)
    which = ("whole loop" if outer else "inner loop (tau_r frozen)") + f" of the {loop.label}"
    if loop.n == 1:
        return (margins(loop_function(loop, observer, outer=outer), poles, closed_loop=which),)
    out = []
    for i in range(loop.n):
        P = _count(_contour(loop_function(loop, observer, joint=i, others=True, outer=outer)))
        L = loop_function(loop, observer, joint=i, outer=outer)
        out.append(margins(L, poles, open_loop_rhp_poles=P, closed_loop=which))
    return tuple(out)


__all__ = [
    "LoopFunction",
    "Margins",
    "NyquistCurve",
    "loop_function",
    "loop_margins",
    "margins",
]
