"""The fast loop (``sigma -> 0`` in ``p = sigma s``), eq. (14), and the admissible inertia ratio.

In the stretched frequency ``p = sigma s`` the loop at the plant input tends, as ``sigma -> 0``,
to

    L_fast(p) = p_alpha(p) / p^nu * M-bar (I + (p / mu) M-bar)^-1 M^-1

(SISO: ``(m-bar / m) p_alpha(p) / (p^nu (1 + (m-bar / mu) p))``): the computed-torque terms
vanish (they are ``O(sigma)``) and ``sigma^nu D(p / sigma) -> p^nu``. The closed fast loop has
exactly the eigenvalues of ``A_psi`` (eq. 14); for ``n = 1`` its characteristic polynomial is
``p^nu (1 + (m-bar / mu) p) + (m-bar / m) p_alpha(p)``. So the only parameters are ``alpha``,
``mu / m-bar`` and ``m-bar / m``: the loop gain is ``m-bar / m``, it is stable for large gain
(roots -> those of ``p_alpha``) and the lower gain margin is the admissible inertia ratio,

    m / m-bar < inertia_ratio_limit(alpha, mu / m-bar) = 1 / (largest critical gain).

:func:`inertia_ratio_limit` computes it from the Nyquist gain margins of ``L_fast`` and,
independently, by bracketing the first root of ``max Re eig(A_psi)`` in ``m / m-bar``.

All of this is the internal-model observer's
(:class:`~imdob.observer.internal_model.InternalModelObserver`): it is the singular limit of a
loop whose observer poles scale like ``1 / sigma`` and whose ``a(s) = 1 - Q_chi`` tends to ``p^nu
/ p_alpha(p)`` in ``p``, with ``A_psi`` the paper's eq. (14) in ``mu`` and ``alpha``. Other
observers have no such limit (Chen's gain is a fixed ``X``), so :meth:`FastLoop.from_loop` takes
that observer explicitly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import control
import numpy as np
from scipy.optimize import brentq

from imdob._display import Display, Displayed, data_frame
from imdob._json import finite_or_none
from imdob.errors import InputError, require_positive
from imdob.loop import figures
from imdob.loop.linear import LinearLoop
from imdob.loop.margins import LoopFunction, Margins, margins
from imdob.loop.poles import EIGENVALUES, ClosedLoopPoles
from imdob.observer.fast_matrix import A_psi
from imdob.observer.filter import output_row, shift_matrix, signal_names, validate_alpha
from imdob.observer.internal_model import InternalModelObserver, validate_gains

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


@dataclass(frozen=True, eq=False)
class FastLoop:
    """The ``sigma -> 0`` loop in ``p = sigma s`` (see module docstring).

    Parameters
    ----------
    M, M_bar : array_like, shape (n, n)
    mu : float
    alpha : tuple of float
        ``(alpha_1, ..., alpha_nu)``.
    """

    M: np.ndarray
    M_bar: np.ndarray
    mu: float | tuple[float, ...]
    alpha: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "M", np.atleast_2d(np.asarray(self.M, dtype=float)))
        object.__setattr__(self, "M_bar", np.atleast_2d(np.asarray(self.M_bar, dtype=float)))
        object.__setattr__(self, "alpha", tuple(float(a) for a in validate_alpha(self.alpha)))
        object.__setattr__(self, "mu", validate_gains("mu", self.mu))

    @classmethod
    def from_loop(cls, loop: LinearLoop, observer: InternalModelObserver) -> FastLoop:
        """The fast part of a linearised loop with the internal-model observer.

        Only that observer has this limit (module docstring), so it is passed explicitly,
        typically ``loop.observer("proposed")``.

        Parameters
        ----------
        loop : LinearLoop
            The linearised loop (its ``M`` and ``M-bar``).
        observer : InternalModelObserver
            Its ``mu`` and ``alpha``.

        Returns
        -------
        FastLoop

        Raises
        ------
        InputError
            ``observer`` is not an internal-model observer.
        """
        if not isinstance(observer, InternalModelObserver):
            raise InputError.rule(
                "observer",
                "be an InternalModelObserver (the fast loop is its limit)",
                type(observer).__name__,
            )
        return cls(loop.M, loop.M_bar, observer.mu, observer.internal_model.alpha)

    @property
    def gains(self) -> np.ndarray:
        """The diagonal of ``K`` (``(n,)``)."""
        return np.broadcast_to(np.asarray(self.mu, dtype=float), (self.n,))

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.M.shape[0])

    @property
    def nu(self) -> int:
        """Order of the internal model."""
        return len(self.alpha)

    def a_psi(self) -> np.ndarray:
        """``A_psi`` of eq. (14).

        Returns
        -------
        ndarray, shape (n (nu + 1), n (nu + 1))
        """
        return A_psi(self.M, self.M_bar, self.alpha, self.mu)

    def blocks(self, broken: Sequence[int] = ()) -> list[control.StateSpace]:
        """Named blocks: inertia ``acc = M^-1 tau``, acceleration filter, ``Q_0``, law.

        Parameters
        ----------
        broken : sequence of int
            Joints whose inertia block reads ``u[i]`` instead of ``tau[i]`` (loop cut there).

        Returns
        -------
        list of control.StateSpace
        """
        n, nu = self.n, self.nu
        plant_in = [f"u[{i}]" if i in broken else f"tau[{i}]" for i in range(n)]
        Mb_inv = np.linalg.inv(self.M_bar)
        a_fl = np.array(self.alpha[::-1]).reshape(nu, 1)
        F = shift_matrix(nu) - a_fl @ output_row(nu)
        return [
            control.ss(
                [],
                [],
                [],
                np.linalg.inv(self.M),
                inputs=plant_in,
                outputs=signal_names("acc", n),
                name="inertia",
            ),
            control.ss(  # p w = M-bar^-1 K (acc - w), tau_p_hat = M-bar w
                -(Mb_inv * self.gains),
                Mb_inv * self.gains,
                self.M_bar,
                0.0,
                inputs=signal_names("acc", n),
                outputs=signal_names("tau_p_hat", n),
                states=signal_names("w", n),
                name="acceleration_filter",
            ),
            control.ss(  # p eta = (A_nu - alpha^fl C_nu) eta + alpha^fl tau (sigma = 0)
                np.kron(np.eye(n), F),
                np.kron(np.eye(n), a_fl),
                np.kron(np.eye(n), output_row(nu)),
                0.0,
                inputs=signal_names("tau", n),
                outputs=signal_names("Qtau", n),
                states=[f"eta[{i}][{j}]" for i in range(n) for j in range(nu)],
                name="q0_filter",
            ),
            control.summing_junction(
                inputs=["tau_r", "-tau_p_hat", "Qtau"], output="tau", dimension=n, name="law"
            ),
        ]

    def closed_loop(self) -> control.LinearICSystem:
        """The closed fast loop, input ``tau_r`` (frozen slow input), output ``tau``.

        Returns
        -------
        control.LinearICSystem
            Its poles are ``eig(A_psi)``.
        """
        n = self.n
        return control.interconnect(
            self.blocks(),
            inputs=signal_names("tau_r", n),
            outputs=signal_names("tau", n),
            name="fast_loop",
        )

    def loop_function(self, label: str = "L_fast") -> LoopFunction:
        """``L_fast`` (n = 1) in factored form, ``a = p^nu / p_alpha(p)``, for
        :func:`imdob.loop.margins.margins`; frequencies in ``p``.

        Parameters
        ----------
        label : str
            Label of the loop.

        Returns
        -------
        LoopFunction
        """
        if self.n != 1:
            raise InputError.rule("fast loop size", "be 1 for loop_function", self.n)
        gain, b = self.M_bar[0, 0] / self.M[0, 0], self.M_bar[0, 0] / self.gains[0]
        roots = np.roots(np.concatenate(([1.0], self.alpha[::-1])))

        def factors(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            a = np.prod(p[:, None] / (p[:, None] - roots[None, :]), axis=1)  # p^nu / p_alpha
            return gain / (1.0 + b * p), a

        speeds = [*np.abs(roots), 1 / b]
        return LoopFunction(label, factors, (0.0,), (1e-3 * min(speeds), 1e3 * max(speeds)))

    def poles(self) -> ClosedLoopPoles:
        """The poles of the closed fast loop, ``eig(A_psi)`` (in ``p``).

        Returns
        -------
        ClosedLoopPoles
        """
        return ClosedLoopPoles(np.linalg.eigvals(self.a_psi()), EIGENVALUES)

    def transfer_function(self) -> control.TransferFunction:
        """SISO ``L_fast(p) = (m-bar / m) p_alpha(p) / (p^nu (1 + (m-bar / mu) p))`` (n = 1).

        Returns
        -------
        control.TransferFunction
        """
        if self.n != 1:
            raise InputError.rule("fast loop size", "be 1 for transfer_function", self.n)
        b = self.M_bar[0, 0] / self.gains[0]
        num = np.concatenate(([1.0], self.alpha[::-1])) * (self.M_bar[0, 0] / self.M[0, 0])
        den = np.polymul(np.concatenate(([1.0], np.zeros(self.nu))), [b, 1.0])
        return control.tf(num / b, den / b, inputs="u", outputs="y", name="L_fast")


def _a_psi_siso(ratios: np.ndarray, mu_over_m_bar: float, alpha: Sequence[float]) -> np.ndarray:
    """``A_psi`` for ``n = 1``, ``m-bar = 1`` and ``m = ratio``, stacked over ``ratios``."""
    r = np.atleast_1d(np.asarray(ratios, dtype=float)).reshape(-1, 1, 1)
    return A_psi(r, np.ones_like(r), alpha, mu_over_m_bar)


def _max_real_eig(ratio: float | np.ndarray, mu_over_m_bar: float, alpha: Sequence[float]):
    """``max Re eig(A_psi)`` at ``m / m-bar = ratio`` (scalar or array)."""
    values = np.linalg.eigvals(_a_psi_siso(ratio, mu_over_m_bar, alpha)).real.max(axis=-1)
    return float(values[0]) if np.ndim(ratio) == 0 else values


@dataclass(frozen=True)
class InertiaRatioLimit:
    """The admissible ``m / m-bar`` of the fast loop, computed two independent ways.

    Attributes
    ----------
    limit : float
        From the Nyquist gain margins of ``L_fast`` (``m = m-bar``): ``1 / max(critical gain)``.
    limit_eig : float
        First root of ``max Re eig(A_psi)`` as ``m / m-bar`` grows from 0 (bracketing + Brent).
    relative_agreement : float
        ``|limit - limit_eig| / limit_eig``.
    crossover : float
        Stretched frequency ``p`` where the fast loop becomes unstable at the limit.
    margins : Margins or None
        Of ``L_fast`` at ``m = m-bar`` (frequencies in ``p``); ``None`` if not requested.
    """

    mu_over_m_bar: float
    alpha: tuple[float, ...]
    limit: float
    limit_eig: float
    relative_agreement: float
    crossover: float
    critical_gains: tuple[float, ...]
    margins: Margins | None = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary.

        Returns
        -------
        dict
        """
        return {
            "mu_over_m_bar": self.mu_over_m_bar,
            "limit_nyquist": finite_or_none(self.limit),
            "limit_eig_A_psi": finite_or_none(self.limit_eig),
            "relative_agreement": finite_or_none(self.relative_agreement),
            "crossover_p": finite_or_none(self.crossover),
            "critical_gains": list(self.critical_gains),
        }


def inertia_ratio_limit(
    mu_over_m_bar: float, alpha: Sequence[float], *, xtol: float = 1e-14, nyquist: bool = True
) -> InertiaRatioLimit:
    """Largest ``m / m-bar`` up to which the fast loop (n = 1) stays stable.

    Parameters
    ----------
    mu_over_m_bar : float
        ``mu / m-bar`` [1/s] (``sigma`` is a pure number), ``> 0``.
    alpha : sequence of float
        ``(alpha_1, ..., alpha_nu)``.
    xtol : float
        Relative tolerance of the eigenvalue root bracketing.
    nyquist : bool
        Also compute the Nyquist response and full margins of ``L_fast`` (``margins``);
        ``False`` keeps only the gain margins (faster, for curves).

    Returns
    -------
    InertiaRatioLimit

    Examples
    --------
    >>> r = inertia_ratio_limit(50 / 3.85, [1, 7, 21, 35, 35, 21, 7])
    >>> round(r.limit, 4), r.relative_agreement < 1e-9
    (1.8907, True)
    """
    mu_over_m_bar = require_positive("mu_over_m_bar", mu_over_m_bar)
    alpha = tuple(float(a) for a in validate_alpha(alpha))
    fast = FastLoop([[1.0]], [[1.0]], mu_over_m_bar, alpha)
    m = None
    if nyquist:
        label = f"L_fast, mu/m-bar = {mu_over_m_bar:.4g}"
        m = margins(fast.loop_function(label), fast.poles(), closed_loop="fast loop, m = m-bar")
    L = fast.transfer_function()
    gms, _, _, wpcs, _, _ = control.stability_margins(L, returnall=True, method="poly")
    gms, wpcs = np.asarray(gms, float), np.asarray(wpcs, float)
    ok = np.isfinite(gms) & (gms > 0)
    gms, wpcs = gms[ok], wpcs[ok]
    if gms.size == 0:
        limit, crossover = np.inf, np.nan
    else:
        k = int(np.argmax(gms))
        limit, crossover = float(1.0 / gms[k]), float(wpcs[k])
    limit_eig = _first_instability(mu_over_m_bar, alpha, xtol)
    agreement = abs(limit - limit_eig) / limit_eig if 0 < limit_eig < np.inf else np.nan
    return InertiaRatioLimit(
        mu_over_m_bar,
        alpha,
        limit,
        limit_eig,
        float(agreement),
        crossover,
        tuple(float(g) for g in np.sort(gms)),
        m,
    )


def _first_instability(mu_over_m_bar: float, alpha: Sequence[float], xtol: float) -> float:
    """Smallest ``m / m-bar`` with ``max Re eig(A_psi) = 0`` above a stable ratio.

    The scan starts at ``1e-3`` and goes down by decades (to ``1e-12``) while the fast loop is
    unstable there: as ``m / m-bar -> 0`` its poles tend to the roots of ``p_alpha`` and one at
    ``-infinity``, so some small ratio is stable, but a lightly damped ``p_alpha`` may need a
    very small one. ``0.0`` if none down to ``1e-12`` is.
    """
    start = 1e-3
    while _max_real_eig(start, mu_over_m_bar, alpha) >= 0:
        start /= 10
        if start < 1e-12:
            return 0.0
    grid = np.geomspace(start, 1e4, 281 + round(40 * np.log10(1e-3 / start)))
    values = _max_real_eig(grid, mu_over_m_bar, alpha)
    crossings = np.flatnonzero(values >= 0)
    if crossings.size == 0:
        return np.inf
    k = int(crossings[0])
    return float(
        brentq(
            _max_real_eig,
            grid[k - 1],
            grid[k],
            args=(mu_over_m_bar, alpha),
            xtol=xtol * grid[k],
            rtol=4 * np.finfo(float).eps,
            maxiter=200,
        )
    )


@dataclass(frozen=True, repr=False)
class InertiaRatioCurve(Displayed):
    """``inertia_ratio_limit`` against ``mu / m-bar`` (a designer's trade-off chart)."""

    mu_over_m_bar: np.ndarray
    limit: np.ndarray
    limit_eig: np.ndarray
    alpha: tuple[float, ...]
    marks: tuple[tuple[str, float, float], ...] = ()  # (label, mu/m-bar, actual m/m-bar)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready data.

        Returns
        -------
        dict
        """
        return {
            "mu_over_m_bar": self.mu_over_m_bar.tolist(),
            "limit": [finite_or_none(x) for x in self.limit],
            "limit_eig_A_psi": [finite_or_none(x) for x in self.limit_eig],
            "marks": [{"label": a, "mu_over_m_bar": b, "ratio": c} for a, b, c in self.marks],
        }

    def to_pandas(self) -> pd.DataFrame:
        """The curve as a :class:`pandas.DataFrame`: index ``mu / m-bar``, columns ``limit``
        (Nyquist) and ``limit_eig`` (``eig(A_psi)``).
        """
        columns = {"limit": self.limit, "limit_eig": self.limit_eig}
        return data_frame(columns, self.mu_over_m_bar, "mu / m_bar")

    def _display(self) -> Display:
        x = self.mu_over_m_bar
        return "admissible inertia ratio against mu / m-bar", [
            ("points", f"{x.size}, mu / m-bar {x[0]:.3g} to {x[-1]:.3g}"),
            ("marks (label, mu / m-bar, m / m-bar)", self.marks),
        ]

    def plot(self, ax: Axes | None = None) -> Figure:
        """The limit against ``mu / m-bar``: :func:`imdob.loop.figures.inertia_ratio_curve`.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Draw here; default a new figure.

        Returns
        -------
        matplotlib.figure.Figure
        """
        return figures.inertia_ratio_curve(self, ax=ax)


def inertia_ratio_curve(
    mu_over_m_bar: Sequence[float] | np.ndarray,
    alpha: Sequence[float],
    marks: Sequence[tuple[str, float, float]] = (),
) -> InertiaRatioCurve:
    """:func:`inertia_ratio_limit` over a grid of ``mu / m-bar``.

    Parameters
    ----------
    mu_over_m_bar : sequence of float or ndarray
        The grid [1/s].
    alpha : sequence of float
        ``(alpha_1, ..., alpha_nu)``.
    marks : sequence of (str, float, float)
        Operating points ``(label, mu / m-bar, actual m / m-bar)`` to mark.

    Returns
    -------
    InertiaRatioCurve
    """
    grid = np.asarray(mu_over_m_bar, dtype=float)
    results = [inertia_ratio_limit(x, alpha, xtol=1e-10, nyquist=False) for x in grid]
    return InertiaRatioCurve(
        grid,
        np.array([r.limit for r in results]),
        np.array([r.limit_eig for r in results]),
        tuple(float(a) for a in alpha),
        tuple((str(a), float(b), float(c)) for a, b, c in marks),
    )


__all__ = [
    "FastLoop",
    "InertiaRatioCurve",
    "InertiaRatioLimit",
    "inertia_ratio_curve",
    "inertia_ratio_limit",
]
