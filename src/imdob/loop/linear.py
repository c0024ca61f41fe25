"""The closed loop linearised at a configuration ``q*``: the model and its structured maps.

Linearisation (docs/theory.md, section 9; Fig. 1, eq. 4 and 11). At a fixed ``q*`` the arm is
``M s^2 q = tau + tau_d`` with ``M = M(q*)``; gravity, Coriolis and centrifugal terms are lumped
into ``tau_d``, as the observer does. The controller uses ``M-bar = M-bar(q*)``; ``N-bar`` drops
out: in the proposed law it enters ``tau_r`` and ``tau_p-hat`` with opposite signs and cancels
exactly, in Chen's it is a feed-forward that is lumped into ``tau_d`` like ``N``. The blocks:

* plant ``q'' = M^-1 (tau + tau_d)`` (states ``q``, ``dq``);
* computed torque (eq. 4) ``tau_r = M-bar (qd'' + kp e1 + kd e2)``, ``e1 = qd - q``,
  ``e2 = qd' - q'``;
* a disturbance observer from ``(q', tau)`` to ``d-hat``, a plug-in of
  :mod:`imdob.observer` (:meth:`~imdob.observer.base.Observer.linear_system`), and the law
  ``tau = tau_r - d-hat``. For the paper's observer
  (:class:`~imdob.observer.internal_model.InternalModelObserver`) ``d-hat = tau_p-hat - Q_chi
  tau``, so ``tau = C(s)(tau_r - tau_p-hat)`` with ``C = 1 / (1 - Q_chi)`` and ``tau_p-hat =
  M-bar F(s) s^2 q``, ``F(s) = (I + (sigma s / mu) M-bar)^-1`` the low-pass through which
  ``zeta'`` estimates ``q''``; for Chen's (:class:`~imdob.observer.chen.ChenObserver`) ``d-hat'
  = L (M-bar q'' - tau - d-hat)``, ``L = X M-bar^-1``.

Every law has the form ``a(s) tau = B(s) tau_r - H(s) q`` with a *scalar* factor ``a``
(:meth:`~imdob.observer.base.Observer.frequency_terms`, which gives ``a``, ``B`` and ``h2 =
H / s^2``), e.g.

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
from typing import TYPE_CHECKING, Any

import numpy as np

from imdob._display import Display, Displayed
from imdob.errors import InputError, require_finite, require_positive
from imdob.observer import OBSERVERS, ChenObserver, InternalModelObserver, Observer

if TYPE_CHECKING:  # pragma: no cover
    from imdob.scenario.model import Scenario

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


@dataclass(frozen=True, eq=False, repr=False)
class LinearLoop(Displayed):
    """The loop linearised at ``q*``: actual ``M``, model ``M-bar``, gains and the observers.

    Parameters
    ----------
    M, M_bar : array_like, shape (n, n)
        Actual and nominal inertia at ``q*`` (symmetric positive definite; scalars for ``n = 1``).
    kp, kd : float
        Computed-torque gains (eq. 4), ``> 0``.
    observers : tuple of Observer
        The observers to analyse, instances of registered classes
        (:data:`imdob.observer.OBSERVERS`) with distinct names; each closes the inner loop in
        turn (:meth:`observer` picks one).
    configuration : tuple of float, optional
        ``q*`` when the loop comes from an arm (labels only).
    label : str
        Short description used in plots and reports.
    lag : tuple of float, optional
        The actual arm's first-order torque lag ``T_a`` per joint [s]
        (:class:`~imdob.plant.friction.ActuatorLag`): the plant is ``M s^2 q = tau /
        (T_a s + 1) + tau_d``: every map has ``M`` replaced by ``M_s = diag(T_a s + 1) M``
        (and ``tau_d`` enters through ``diag(T_a s + 1)``), the closed-loop state matrices and
        poles (:mod:`imdob.loop.poles`) have ``n`` more states, and so has the sampled loop
        (:class:`~imdob.digital.linear.DigitalLoop`). ``None``: ideal torque sources.

    Examples
    --------
    >>> from imdob.observer import ChenObserver, InternalModelObserver
    >>> from imdob.observer.filter import InternalModel
    >>> im = InternalModel.design([0, 2, 3, 5], sigma=1e-3)
    >>> observers = (InternalModelObserver(50, im), ChenObserver(1000))
    >>> loop = LinearLoop.siso(3.4, 3.85, kp=45, kd=10, observers=observers)
    >>> r = loop.response(np.array([2j]))
    >>> float(abs(r["e/tau_d"][0, 0, 0]))          # exact internal-model zero
    0.0
    """

    M: np.ndarray
    M_bar: np.ndarray
    kp: float
    kd: float
    observers: tuple[Observer, ...]
    configuration: tuple[float, ...] | None = None
    label: str = "loop"
    lag: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        M = _matrix("M", self.M)
        object.__setattr__(self, "M", M)
        if self.lag is not None:
            lag = tuple(require_positive(f"lag[{i}]", v) for i, v in enumerate(self.lag))
            if len(lag) != M.shape[0]:
                raise InputError.rule("lag", f"have one entry per joint ({M.shape[0]})", lag)
            object.__setattr__(self, "lag", lag)
        object.__setattr__(self, "M_bar", _matrix("M_bar", self.M_bar, M.shape[0]))
        for name in ("kp", "kd"):
            object.__setattr__(self, name, require_positive(name, getattr(self, name)))
        if isinstance(self.observers, Observer) or not isinstance(self.observers, Sequence):
            raise InputError.rule(
                "observers", "be a sequence of observers", type(self.observers).__name__
            )
        found = tuple(OBSERVERS.check_instance(o, "observers") for o in self.observers)
        names = [o.name for o in found]
        if len(set(names)) != len(names):
            raise InputError.rule("observers", "have distinct names", names)
        object.__setattr__(self, "observers", found)

    # ----------------------------------------------------------------- construction
    @classmethod
    def siso(
        cls,
        m: float,
        m_bar: float,
        *,
        kp: float,
        kd: float,
        observers: Sequence[Observer],
        label: str | None = None,
        configuration: tuple[float, ...] | None = None,
    ) -> LinearLoop:
        """One joint: actual inertia ``m``, model inertia ``m_bar`` (both ``> 0``).

        Parameters
        ----------
        m, m_bar : float
            Actual and model inertia [kg m^2].
        kp, kd : float
            Gains (eq. 4).
        observers : sequence of Observer
            The observers (their gains are built for one joint: Chen's ``X = c``).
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
            np.array([[m]]),
            np.array([[m_bar]]),
            kp,
            kd,
            tuple(observers),
            configuration=configuration,
            label=label or f"SISO m = {m:.4g}, m-bar = {m_bar:.4g}",
        )

    @classmethod
    def from_scenario(
        cls, scenario: Scenario, configuration: Sequence[float] | None = None
    ) -> LinearLoop:
        """The coupled arm at ``q*`` (default: :func:`default_configuration`), with every
        observer of the scenario (:attr:`Scenario.observers <imdob.scenario.model.Scenario>`).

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
        return cls(
            M,
            Mb,
            scenario.kp,
            scenario.kd,
            scenario.observers,
            configuration=q,
            label="coupled arm at q* = (" + ", ".join(f"{v:.4g}" for v in q) + ") rad",
            lag=None if scenario.actuator is None else scenario.actuator.time_constant,
        )

    def joint(self, i: int) -> LinearLoop:
        """The decoupled SISO loop of joint ``i`` (0-based): ``M_ii`` against ``M-bar_ii``.

        Each observer is the joint's (:meth:`~imdob.observer.base.Observer.for_joint`: the
        internal-model observer's ``mu_i``; Chen's ``X = c``, the diagonal entry of the
        ``n``-joint ``X``).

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
            np.array([[self.M[i, i]]]),
            np.array([[self.M_bar[i, i]]]),
            self.kp,
            self.kd,
            tuple(obs.for_joint(i) for obs in self.observers),
            configuration=self.configuration,
            label=f"joint {i + 1} (diagonal, SISO)",
            lag=None if self.lag is None else self.lag[i : i + 1],
        )

    # ----------------------------------------------------------------- observers
    def observer(self, which: str | Observer) -> Observer:
        """One observer: by name among :attr:`observers`, or an instance of a registered class.

        Parameters
        ----------
        which : str or Observer
            The name of one of the loop's observers, or an observer instance (which need not
            be one of the loop's: e.g. another parameter setting).

        Returns
        -------
        Observer

        Raises
        ------
        InputError
            An unknown name, or an object that is not an instance of a registered observer.
        """
        if isinstance(which, str):
            for obs in self.observers:
                if obs.name == which:
                    return obs
            names = ", ".join(o.name for o in self.observers) or "none"
            raise InputError.rule("observer", f"be one of the loop's observers ({names})", which)
        return OBSERVERS.check_instance(which)

    def internal_model_observer(self, which: str | Observer = "proposed") -> InternalModelObserver:
        """:meth:`observer`, which must be an internal-model observer (the paper's, whose fast
        loop and ``sigma`` the analyses follow; one line for another observer).

        Parameters
        ----------
        which : str or Observer
            As for :meth:`observer`.

        Returns
        -------
        InternalModelObserver
        """
        observer = self.observer(which)
        if not isinstance(observer, InternalModelObserver):
            raise InputError.rule("observer", "be an InternalModelObserver", observer.name)
        return observer

    def with_observer(self, observer: Observer) -> LinearLoop:
        """The same loop with ``observer`` in place of the one of the same name (or added).

        Parameters
        ----------
        observer : Observer
            An instance of a registered observer class.

        Returns
        -------
        LinearLoop
        """
        obs = OBSERVERS.check_instance(observer)
        names = [o.name for o in self.observers]
        if obs.name in names:
            observers = tuple(obs if o.name == obs.name else o for o in self.observers)
        else:
            observers = (*self.observers, obs)
        return replace(self, observers=observers)

    # ----------------------------------------------------------------- properties
    @property
    def n(self) -> int:
        """Number of joints in the loop."""
        return int(self.M.shape[0])

    # ----------------------------------------------------------------- structured evaluation
    def factors(
        self, s: np.ndarray | complex, observer: str | Observer = "proposed", *, outer: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """The loop at the plant input as ``L = K / a`` with a scalar ``a`` (module docstring).

        Parameters
        ----------
        s : complex or array_like of complex
            Points of the complex plane [1/s].
        observer : str or Observer
            Which observer closes the inner loop (:meth:`observer`).
        outer : bool
            ``False``: ``tau_r`` frozen (``L``); ``True``: the computed-torque loop closed too
            (``L_full``).

        Returns
        -------
        a : ndarray, shape (N,)
            The observer's scalar factor (:meth:`~imdob.observer.base.Observer.frequency_terms`):
            ``1 - Q_chi`` for the proposed observer, in factored form (exactly 0 at the
            internal-model frequencies), ``s`` for Chen's.
        K : ndarray, shape (N, n, n)
            ``(H / s^2 [+ B M-bar (kd s + kp) / s^2]) M^-1``; finite except at ``s = 0`` for
            ``outer=True``.
        """
        s = np.atleast_1d(np.asarray(s, dtype=complex)).ravel()
        t = self.observer(observer).frequency_terms(self, s)
        return t["a"][:, 0, 0], self._k(s, t, outer)

    def _k(self, s: np.ndarray, terms: dict[str, np.ndarray], outer: bool) -> np.ndarray:
        """``K`` of :meth:`factors` from the observer's ``frequency_terms``."""
        h = terms["h2"]
        if outer:
            ss = s[:, None, None]
            with np.errstate(divide="ignore", invalid="ignore"):
                h = h + terms["B"] @ self.M_bar * ((self.kd * ss + self.kp) / ss**2)
        if self.lag is None:
            return h @ np.linalg.inv(self.M)
        return h @ np.linalg.inv(self._lagged(s) @ self.M)

    def _lagged(self, s: np.ndarray) -> np.ndarray:
        """``diag(T_a s + 1)`` at the points ``s``, ``(N, n, n)`` (:attr:`lag`)."""
        lag = np.asarray(self.lag)
        return np.einsum("k,ij->kij", s, np.diag(lag)) + np.eye(self.n)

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
        points = np.atleast_1d(np.asarray(s, dtype=complex)).ravel()
        s = points[:, None, None]
        if self.lag is None:
            return -np.linalg.inv(self.M * s**2 + self.M_bar * (self.kd * s + self.kp))
        lagged = self._lagged(points)
        den = lagged @ self.M * s**2 + self.M_bar * (self.kd * s + self.kp)
        return -np.linalg.inv(den) @ lagged

    def response(self, s: np.ndarray | complex, observer: str | Observer = "proposed") -> dict:
        """Every map of :data:`MAPS` at the complex points ``s``, in factored form.

        Parameters
        ----------
        s : complex or array_like of complex
            Points of the complex plane [1/s].
        observer : str or Observer
            Which observer closes the inner loop (:meth:`observer`).

        Returns
        -------
        dict of str to ndarray, each of shape ``(len(s), n, n)``
            ``L`` and ``L_full`` are ``inf`` where ``a(s) = 0`` (for the proposed observer the
            poles of ``C`` at the internal-model frequencies); everything else is finite on the
            imaginary axis.
        """
        s = np.atleast_1d(np.asarray(s, dtype=complex)).ravel()
        t = self.observer(observer).frequency_terms(self, s, maps=True)
        n = self.n
        eye = np.broadcast_to(np.eye(n), (s.size, n, n))
        ss = s[:, None, None]
        M, Mb, a = self.M, self.M_bar, t["a"]
        residual, into = t["residual"], eye  # tau_d enters Den q through `into`
        if self.lag is not None:  # M -> M_s = diag(T_a s + 1) M, tau_d through diag(T_a s + 1)
            into = self._lagged(s)
            residual = residual + a * ss**2 * ((into - eye) @ M)
            M = into @ M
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
            "e/tau_d": -a * den_inv if self.lag is None else -a * den_inv @ into,
            "tau/tau_d": s_full - eye if self.lag is None else (s_full - eye) @ into,
            "e/qd": den_inv @ residual,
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

    def _display(self) -> Display:
        return f"linear loop, {self.label}", [
            ("joints", self.n),
            ("observers", tuple(o.name for o in self.observers)),
            ("kp, kd", (self.kp, self.kd)),
            ("eig(M-bar^-1 M)", tuple(np.linalg.eigvals(np.linalg.solve(self.M_bar, self.M)).real)),
        ]

    def to_dict(self) -> dict[str, Any]:
        """The loop's data, JSON-ready: ``M``, ``M_bar``, gains and ``observers`` (each
        observer's :meth:`~imdob.observer.base.Observer.to_dict`, by name).

        The keys of ``imdob loop --json`` from before observers were plug-ins stay, for its
        readers, when the loop has those observers: ``mu``, ``sigma``, ``alpha`` (the
        coefficients of ``p_alpha``) and ``frequencies`` of the internal-model observer,
        ``chen_X`` of Chen's.

        Returns
        -------
        dict
        """
        out: dict[str, Any] = {
            "label": self.label,
            "configuration": None if self.configuration is None else list(self.configuration),
            "M": self.M.tolist(),
            "M_bar": self.M_bar.tolist(),
            "kp": self.kp,
            "kd": self.kd,
        }
        for obs in self.observers:
            if isinstance(obs, InternalModelObserver):
                im = obs.internal_model
                out |= {
                    "mu": obs.mu,
                    "sigma": obs.sigma,
                    "alpha": list(im.alpha),
                    "frequencies": list(im.disturbance.frequencies),
                }
            elif isinstance(obs, ChenObserver):
                out["chen_X"] = obs.gain(self.n).tolist()
        out["observers"] = {obs.name: obs.to_dict() for obs in self.observers}
        if self.lag is not None:  # left out without: outputs stay as they were
            out["lag"] = list(self.lag)
        return out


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
    "LinearLoop",
    "default_configuration",
    "omega_range",
    "validate_configuration",
    "validate_omega",
]
