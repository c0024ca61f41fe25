"""The closed loop linearised at a configuration ``q*``: the model and its structured maps.

Linearisation (docs/theory.md, section 9; Fig. 1, eq. 4 and 11). At a fixed ``q*`` the arm is ``M
s^2 q = tau +
tau_d`` with ``M = M(q*)``; gravity, Coriolis and centrifugal terms are lumped into ``tau_d``,
as the observer does. The controller uses ``M-bar = M-bar(q*)``; ``N-bar`` drops out: in the
proposed law it enters ``tau_r`` and ``tau_p-hat`` with opposite signs and cancels exactly, in
Chen's it is a feed-forward that is lumped into ``tau_d`` like ``N``. The blocks:

* plant ``q'' = M^-1 (tau + tau_d)`` (states ``q``, ``dq``);
* computed torque (eq. 4) ``tau_r = M-bar (qd'' + kp e1 + kd e2)``, ``e1 = qd - q``,
  ``e2 = qd' - q'``;
* zeta filter ``zeta' = -(mu / sigma) M-bar^-1 (zeta - q')``, ``tau_p-hat = M-bar zeta' =
  (mu / sigma)(q' - zeta)``. As a map, ``tau_p-hat = M-bar F(s) s^2 q`` with
  ``F(s) = (I + (sigma s / mu) M-bar)^-1``: ``F`` is the low-pass through which ``zeta'``
  estimates ``q''`` (SISO: ``F = 1 / (1 + sigma m-bar s / mu)``);
* Q filter ``Q_chi(s) I_n`` in the eta coordinates (:meth:`InternalModel.scaled_matrices`);
* proposed law ``tau = tau_r - tau_p-hat + Q_chi tau``, i.e. ``tau = C(s)(tau_r - tau_p-hat)``
  with ``C = 1 / (1 - Q_chi)``;
* Chen's observer linearised, ``d-hat' = L (M-bar q'' - tau - d-hat)``, ``L = X M-bar^-1``,
  realised as ``z' = -L z - L (tau + X q')``, ``d-hat = z + X q'``; law ``tau = tau_r - d-hat``.

Every law has the form ``a(s) tau = B(s) tau_r - H(s) q`` with a *scalar* factor ``a``:

=========  ===================  ===============  =========================
observer   ``a(s)``             ``B(s)``         ``H(s)``
=========  ===================  ===============  =========================
proposed   ``1 - Q_chi(s)``     ``I``            ``M-bar F(s) s^2``
Chen       ``s``                ``s I + L``      ``X s^2``
=========  ===================  ===============  =========================

so with ``Den(s) = a M s^2 + B M-bar (kd s + kp) + H`` the closed-loop maps are

    e / tau_d = -a Den^-1,     S_full = a M s^2 Den^-1,     tau / tau_d = S_full - I,
    e / qd = Den^-1 (Den - B M-bar (s^2 + kd s + kp)),

and the loop at the plant input with ``tau_r`` frozen is ``L = (H / s^2) M^-1 / a``; for the
proposed observer ``L = C(s) M-bar F(s) M^-1`` (SISO: ``C (m-bar / m) F``, the paper's
unit-feedback reading). With the outer loop closed too,
``L_full = (H / s^2 + B M-bar (kd s + kp) / s^2) M^-1 / a``.

Numerics: at ``sigma = 1e-3`` the factor ``1 - Q_chi(j w)`` is ``~1e-19`` at low frequency. No
floating-point realization resolves it (``G = alpha^fl - Delta_sigma delta^fl`` even loses
``delta`` below ``1e-16 alpha``), so :meth:`LinearLoop.response` evaluates every map in the
factored form above with ``1 - Q_chi = sigma^nu D(s) / p_alpha(sigma s)`` from
:meth:`InternalModel.one_minus_q`: the internal-model zeros stay exact. The same loop as
python-control interconnections (for simulation and cross-checks) is built by
:mod:`imdob.loop.blocks`, its state matrices and exact closed-loop poles by
:mod:`imdob.loop.poles`, margins and Nyquist counts on the factored ``L = K / a``
(:meth:`LinearLoop.factors`) by :mod:`imdob.loop.margins`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from imdob._registry import Registry
from imdob.controllers import chen_gain
from imdob.errors import InputError, require_finite, require_positive
from imdob.observer.filter import InternalModel

if TYPE_CHECKING:  # pragma: no cover
    from imdob.scenario.model import Scenario

Observer = Literal["proposed", "chen"]

#: The observers of the loop, by name (parsing, iteration, error messages).
OBSERVERS: Registry[str] = Registry(
    "observer",
    {
        "proposed": "the paper's observer with the internal model Q_chi (Fig. 1, eq. 11)",
        "chen": "Chen et al.'s nonlinear disturbance observer [11], linearised",
    },
)

#: Names of the maps returned by :meth:`LinearLoop.response`.
MAPS: tuple[str, ...] = (
    "Q",
    "one_minus_Q",
    "F",
    "L",
    "L_full",
    "S",
    "S_full",
    "e/tau_d",
    "tau/tau_d",
    "e/qd",
)


def omega_range(nu: int) -> tuple[float, float]:
    """The frequencies [rad/s] whose responses are representable: ``omega^nu`` within double
    precision, ``[10^-k, 10^k]`` with ``k = min(100, 300 / nu)``.

    Parameters
    ----------
    nu : int
        Order of the internal model (``1 - Q_chi`` has ``nu`` factors of size ``|s|``).

    Returns
    -------
    (float, float)
    """
    k = min(100.0, 300.0 / nu)
    return 10.0**-k, 10.0**k


def validate_omega(
    omega: Sequence[float] | np.ndarray, name: str = "omega", nu: int | None = None
) -> np.ndarray:
    """Check a frequency grid [rad/s]: non-empty, finite, ``> 0``, strictly increasing, and
    with ``nu``, inside :func:`omega_range`.

    Parameters
    ----------
    omega : array_like
        The grid.
    name : str
        Parameter named in the error message.
    nu : int, optional
        Order of the internal model.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> validate_omega([1, 2, 3])
    array([1., 2., 3.])
    """
    try:
        w = np.asarray(omega, dtype=float).ravel()
    except (TypeError, ValueError):
        raise InputError.rule(name, "be a list of numbers", omega) from None
    if w.size == 0:
        raise InputError.rule(name, "be a non-empty frequency grid", w.tolist())
    if not np.all(np.isfinite(w)):
        raise InputError.rule(name, "contain only finite numbers", w.tolist())
    if np.any(w <= 0):
        raise InputError.rule(name, "contain only frequencies > 0", w.tolist())
    if np.any(np.diff(w) <= 0):
        raise InputError.rule(name, "be strictly increasing", w.tolist())
    if nu is not None:
        lo, hi = omega_range(nu)
        bad = w[(w < lo) | (w > hi)]
        if bad.size:
            raise InputError.rule(
                name,
                f"lie in [{lo:.2g}, {hi:.2g}] rad/s (omega^nu representable in double "
                f"precision, nu = {nu})",
                float(bad[0]),
            )
    return w


def _matrix(name: str, value: object, n: int | None = None) -> np.ndarray:
    """A read-only square float matrix (a scalar is 1x1), symmetric positive definite."""
    a = np.atleast_2d(np.asarray(value, dtype=float)).copy()
    if a.ndim != 2 or a.shape[0] != a.shape[1] or (n is not None and a.shape[0] != n):
        raise InputError.rule(name, "be a square matrix of the loop's size", a.tolist())
    if not np.all(np.isfinite(a)):
        raise InputError.rule(name, "be finite", a.tolist())
    if not np.allclose(a, a.T, rtol=1e-12, atol=0.0) or np.linalg.eigvalsh(a).min() <= 0:
        raise InputError.rule(name, "be symmetric positive definite", a.tolist())
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class LinearLoop:
    """The loop linearised at ``q*``: actual ``M``, model ``M-bar``, gains and both observers.

    Parameters
    ----------
    M, M_bar : array_like, shape (n, n)
        Actual and nominal inertia at ``q*`` (symmetric positive definite; scalars for ``n = 1``).
    kp, kd : float
        Computed-torque gains (eq. 4), ``> 0``.
    mu : float
        Observer gain, ``Lambda = mu M-bar^-1``.
    internal_model : InternalModel
        ``Q_chi``: frequency set, ``alpha`` and ``sigma``.
    chen_X : array_like, shape (n, n)
        Chen's gain ``X`` (see :func:`chen_gain`).
    configuration : tuple of float, optional
        ``q*`` when the loop comes from an arm (labels only).
    label : str
        Short description used in plots and reports.

    Examples
    --------
    >>> from imdob.observer.filter import InternalModel
    >>> im = InternalModel.design([0, 2, 3, 5], sigma=1e-3)
    >>> loop = LinearLoop.siso(3.4, 3.85, kp=45, kd=10, mu=50, internal_model=im, chen_c=1000)
    >>> r = loop.response(np.array([2j]))
    >>> float(abs(r["e/tau_d"][0, 0, 0]))          # exact internal-model zero
    0.0
    """

    M: np.ndarray
    M_bar: np.ndarray
    kp: float
    kd: float
    mu: float
    internal_model: InternalModel
    chen_X: np.ndarray
    configuration: tuple[float, ...] | None = None
    label: str = "loop"

    def __post_init__(self) -> None:
        M = _matrix("M", self.M)
        object.__setattr__(self, "M", M)
        object.__setattr__(self, "M_bar", _matrix("M_bar", self.M_bar, M.shape[0]))
        X = np.atleast_2d(np.asarray(self.chen_X, dtype=float)).copy()
        if X.shape != M.shape or not np.all(np.isfinite(X)):
            raise InputError.rule("chen_X", f"be a finite {M.shape} matrix", X.tolist())
        X.flags.writeable = False
        object.__setattr__(self, "chen_X", X)
        for name in ("kp", "kd", "mu"):
            object.__setattr__(self, name, require_positive(name, getattr(self, name)))

    # ----------------------------------------------------------------- construction
    @classmethod
    def siso(
        cls,
        m: float,
        m_bar: float,
        *,
        kp: float,
        kd: float,
        mu: float,
        internal_model: InternalModel,
        chen_c: float,
        label: str | None = None,
        configuration: tuple[float, ...] | None = None,
    ) -> LinearLoop:
        """One joint: actual inertia ``m``, model inertia ``m_bar`` (both ``> 0``).

        Parameters
        ----------
        m, m_bar : float
            Actual and model inertia [kg m^2].
        kp, kd, mu : float
            Gains (eq. 4) and the observer gain.
        internal_model : InternalModel
            ``Q_chi``.
        chen_c : float
            Chen's gain ``c`` (``X = c``).
        label : str, optional
            Label of the loop.
        configuration : tuple of float, optional
            ``q*`` (labels only).

        Returns
        -------
        LinearLoop
        """
        m = require_positive("m", m)
        m_bar = require_positive("m_bar", m_bar)
        return cls(
            [[m]],
            [[m_bar]],
            kp,
            kd,
            mu,
            internal_model,
            chen_gain(chen_c, 1),
            configuration=configuration,
            label=label or f"SISO m = {m:.4g}, m-bar = {m_bar:.4g}",
        )

    @classmethod
    def from_scenario(
        cls, scenario: Scenario, configuration: Sequence[float] | None = None
    ) -> LinearLoop:
        """The coupled arm at ``q*`` (default: :func:`default_configuration`).

        Parameters
        ----------
        scenario : Scenario
            From :func:`imdob.scenario.model.load_scenario`.
        configuration : sequence of float, optional
            ``q*`` [rad], length ``n``.

        Returns
        -------
        LinearLoop

        Raises
        ------
        InputError
            A configuration of the wrong length or with non-finite entries.
        """

        q = default_configuration(scenario) if configuration is None else configuration
        q = validate_configuration(q, scenario.n)
        M = scenario.arm("actual").inertia(np.array(q))
        Mb = scenario.arm("nominal").inertia(np.array(q))
        s = scenario
        return cls(
            M,
            Mb,
            s.kp,
            s.kd,
            s.mu,
            s.internal_model,
            chen_gain(s.chen_c, s.n),
            configuration=q,
            label="coupled arm at q* = (" + ", ".join(f"{v:.4g}" for v in q) + ") rad",
        )

    def joint(self, i: int) -> LinearLoop:
        """The decoupled SISO loop of joint ``i`` (0-based): ``M_ii`` against ``M-bar_ii``.

        Parameters
        ----------
        i : int
            0-based joint.

        Returns
        -------
        LinearLoop
        """
        if not 0 <= i < self.n:
            raise InputError.rule("joint", f"be in 1..{self.n}", i + 1)
        return LinearLoop(
            [[self.M[i, i]]],
            [[self.M_bar[i, i]]],
            self.kp,
            self.kd,
            self.mu,
            self.internal_model,
            [[self.chen_X[i, i]]],
            configuration=self.configuration,
            label=f"joint {i + 1} (diagonal, SISO)",
        )

    # ----------------------------------------------------------------- properties
    @property
    def n(self) -> int:
        """Number of joints in the loop."""
        return int(self.M.shape[0])

    @property
    def sigma(self) -> float:
        """Time-scale parameter of the observer."""
        return self.internal_model.sigma

    @property
    def chen_L(self) -> np.ndarray:
        """Chen's observer gain ``L = X M-bar^-1``."""
        return self.chen_X @ np.linalg.inv(self.M_bar)

    # ----------------------------------------------------------------- structured evaluation
    def _terms(self, s: np.ndarray, observer: str, maps: bool = False) -> dict[str, np.ndarray]:
        """The observer's entries of the table in the module docstring at the points ``s``.

        ``a`` has shape ``(N, 1, 1)``; ``h2 = H / s^2`` and ``B`` shape ``(N, n, n)``. With
        ``maps``, also ``F``, ``Q``, ``one_minus_Q`` and ``residual`` (the numerator of ``e / qd``
        before ``Den^-1``), for :meth:`response`.
        """
        n = self.n
        eye = np.broadcast_to(np.eye(n), (s.size, n, n))
        ss = s[:, None, None]
        M, Mb = self.M, self.M_bar
        if OBSERVERS.check(observer) == "proposed":
            im = self.internal_model
            a = im.one_minus_q(s)[:, None, None]
            c = self.sigma / self.mu
            F = np.linalg.inv(eye + c * ss * Mb)
            terms = {"a": a, "h2": Mb @ F, "B": eye}
            if maps:
                terms |= {
                    "F": F,
                    "Q": im.q(s)[:, None, None] * eye,
                    "one_minus_Q": a * eye,
                    "residual": ss**2 * (a * M - c * ss * (Mb @ Mb @ F)),
                }
            return terms
        Lc = self.chen_L
        terms = {
            "a": ss * np.ones((1, 1, 1)),
            "h2": np.broadcast_to(self.chen_X, (s.size, n, n)),
            "B": ss * eye + Lc,
        }
        if maps:
            F = np.linalg.solve(ss * eye + Lc, np.broadcast_to(Lc, (s.size, n, n)))
            terms |= {
                "F": F,
                "Q": F,
                "one_minus_Q": np.linalg.solve(ss * eye + Lc, ss * eye),
                "residual": ss**3 * (M - Mb),
            }
        return terms

    def factors(
        self, s: np.ndarray | complex, observer: Observer = "proposed", *, outer: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """The loop at the plant input as ``L = K / a`` with a scalar ``a`` (module docstring).

        Parameters
        ----------
        s : complex or array_like of complex
            Points of the complex plane [1/s].
        observer : {"proposed", "chen"}
            Which observer closes the inner loop.
        outer : bool
            ``False``: ``tau_r`` frozen (``L``); ``True``: the computed-torque loop closed too
            (``L_full``).

        Returns
        -------
        a : ndarray, shape (N,)
            ``1 - Q_chi`` (proposed, in factored form: exactly 0 at the internal-model
            frequencies) or ``s`` (Chen).
        K : ndarray, shape (N, n, n)
            ``(H / s^2 [+ B M-bar (kd s + kp) / s^2]) M^-1``; finite except at ``s = 0`` for
            ``outer=True``.
        """
        s = np.atleast_1d(np.asarray(s, dtype=complex)).ravel()
        t = self._terms(s, observer)
        return t["a"][:, 0, 0], self._k(s, t, outer)

    def _k(self, s: np.ndarray, terms: dict[str, np.ndarray], outer: bool) -> np.ndarray:
        """``K`` of :meth:`factors` from :meth:`_terms`."""
        h = terms["h2"]
        if outer:
            ss = s[:, None, None]
            with np.errstate(divide="ignore", invalid="ignore"):
                h = h + terms["B"] @ self.M_bar * ((self.kd * ss + self.kp) / ss**2)
        return h @ np.linalg.inv(self.M)

    def computed_torque_error(self, s: np.ndarray | complex) -> np.ndarray:
        """``e / tau_d`` of computed torque alone (no observer): ``-(M s^2 + M-bar (kd s +
        kp))^-1``.

        Parameters
        ----------
        s : complex or array_like of complex
            Points of the complex plane [1/s].

        Returns
        -------
        ndarray, shape (N, n, n)
        """
        s = np.atleast_1d(np.asarray(s, dtype=complex)).ravel()[:, None, None]
        return -np.linalg.inv(self.M * s**2 + self.M_bar * (self.kd * s + self.kp))

    def response(self, s: np.ndarray | complex, observer: Observer = "proposed") -> dict:
        """Every map of :data:`MAPS` at the complex points ``s``, in factored form.

        Parameters
        ----------
        s : complex or array_like of complex
            Points of the complex plane [1/s].
        observer : {"proposed", "chen"}
            Which observer closes the inner loop.

        Returns
        -------
        dict of str to ndarray, each of shape ``(len(s), n, n)``
            ``L`` and ``L_full`` are ``inf`` where ``a(s) = 0`` (the poles of ``C`` at the
            internal-model frequencies); everything else is finite on the imaginary axis.
        """
        s = np.atleast_1d(np.asarray(s, dtype=complex)).ravel()
        t = self._terms(s, observer, maps=True)
        n = self.n
        eye = np.broadcast_to(np.eye(n), (s.size, n, n))
        ss = s[:, None, None]
        M, Mb, a = self.M, self.M_bar, t["a"]
        outer = (self.kd * ss + self.kp) * eye  # kd s + kp
        den = a * M * ss**2 + t["B"] @ Mb @ outer + t["h2"] * ss**2
        den_inv = np.linalg.inv(den)
        s_full = a * (M @ den_inv) * ss**2
        zero = (a == 0).ravel()
        with np.errstate(divide="ignore", invalid="ignore"):  # a = 0: poles of C, L infinite
            L = self._k(s, t, False) / a
            L_full = self._k(s, t, True) / a
        L[zero] = np.inf
        L_full[zero | (s == 0)] = np.inf
        return {
            "Q": t["Q"],
            "one_minus_Q": t["one_minus_Q"],
            "F": t["F"],
            "L": L,
            "L_full": L_full,
            "S": a * M @ np.linalg.inv(a * M + t["h2"]),
            "S_full": s_full,
            "e/tau_d": -a * den_inv,
            "tau/tau_d": s_full - eye,
            "e/qd": den_inv @ t["residual"],
        }

    def with_inertia(self, M: np.ndarray, label: str) -> LinearLoop:
        """The same loop with another actual inertia ``M`` (same ``M-bar``, gains, observers).

        Parameters
        ----------
        M : array_like, shape (n, n)
            Actual inertia, symmetric positive definite.
        label : str
            Label of the new loop.

        Returns
        -------
        LinearLoop
        """
        return replace(self, M=M, label=label)

    def to_dict(self) -> dict[str, Any]:
        """The loop's data, JSON-ready (``M``, ``M_bar``, gains, ``sigma``, ``alpha``, ...).

        Returns
        -------
        dict
        """
        im = self.internal_model
        return {
            "label": self.label,
            "configuration": None if self.configuration is None else list(self.configuration),
            "M": self.M.tolist(),
            "M_bar": self.M_bar.tolist(),
            "kp": self.kp,
            "kd": self.kd,
            "mu": self.mu,
            "sigma": self.sigma,
            "alpha": list(im.alpha),
            "frequencies": list(im.disturbance.frequencies),
            "chen_X": self.chen_X.tolist(),
        }


def default_configuration(scenario: Scenario) -> tuple[float, ...]:
    """The default ``q*``: the reference offsets (its mean over a period) for the paper's arm,
    the reference at ``t = 0`` for a URDF arm (its start, inside the joint limits).

    Parameters
    ----------
    scenario : Scenario
        The scenario.

    Returns
    -------
    tuple of float

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> [round(q, 4) for q in default_configuration(load_scenario())]   # (0, pi/12)
    [0.0, 0.2618]
    """
    if scenario.robot is not None:
        return tuple(float(r.derivative(0.0)) for r in scenario.reference)
    return tuple(float(r.offset) for r in scenario.reference)


def validate_configuration(
    q: Sequence[float], n: int, name: str = "configuration"
) -> tuple[float, ...]:
    """``q*`` as a tuple of ``n`` finite floats, else :class:`InputError`.

    Parameters
    ----------
    q : sequence of float
        The configuration [rad].
    n : int
        Number of joints.
    name : str
        Parameter named in the error message.

    Returns
    -------
    tuple of float
    """
    values = list(q)
    if len(values) != n:
        raise InputError.rule(name, f"have length {n} (one angle per joint)", values)
    return tuple(require_finite(name, v) for v in values)


__all__ = [
    "MAPS",
    "OBSERVERS",
    "LinearLoop",
    "Observer",
    "chen_gain",
    "default_configuration",
    "omega_range",
    "validate_configuration",
    "validate_omega",
]
