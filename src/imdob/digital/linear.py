"""The discrete closed loop of the linearised arm: stability, the limits, the notch depths.

The loop is :class:`~imdob.loop.linear.LinearLoop`'s (the arm at ``q*``, ``M q'' = u + tau_d``,
``N`` and ``N-bar`` lumped into ``tau_d``) with the digital controller of
:mod:`imdob.digital.controller` at ``M-bar(q*)``:

* plant, torque held over each sample (exact): ``q_k+1 = q_k + Ts q'_k + Ts^2/2 M^-1 u_k``,
  ``q'_k+1 = q'_k + Ts M^-1 u_k``;
* sensors: ``q`` exact; ``q'`` exact or the backward difference ``(q_k - q_k-1) / Ts``,
  optionally through the first-order low-pass (quantization and noise are not linear: the
  sampled-data simulation shows what they cost);
* controller blocks discretized by the method (:mod:`imdob.digital.methods`), saturation
  inactive; ``delay = 1`` adds one held torque per joint.

The blocks are joined by signal name and the algebraic loops of the ``tustin`` feedthroughs are
solved exactly (:meth:`DigitalLoop.matrix`). The loop is stable when the spectral radius of
its state matrix is below 1.

:func:`sample_period_limit` is the smallest ``Ts`` at which the loop loses stability: a
geometric scan (factor 1.25) upwards from well below the fastest continuous time constant
(``sigma min eig(M-bar) / mu`` for the proposed observer, ``1 / rho(X M-bar^-1)`` for Chen's),
then Brent's method on ``log rho(Ts)`` to ``rtol``. :func:`sigma_min` is the smallest ``sigma``
of the stable interval found scanning down from 0.999 at the given ``Ts``, refined the same way.
All of it is well conditioned for small ``sigma``: the internal-model block lives in the
``eta`` coordinates, whose entries are bounded by ``alpha`` and ``Ts / sigma``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import control
import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq

from imdob.digital.controller import CT, Controller, check_controller, controller_name
from imdob.digital.methods import DISCRETIZATIONS
from imdob.errors import InputError, require_positive
from imdob.loop.linear import LinearLoop
from imdob.observer import ChenObserver, InternalModelObserver, Observer
from imdob.observer.base import DigitalBlock
from imdob.observer.filter import InternalModel, signal_names, validate_sigma
from imdob.scenario.digital import VELOCITY_SOURCES, DigitalSettings

#: Scan factor between trial values of ``Ts`` or ``sigma``.
SCAN_FACTOR = 1.25
#: Largest ``sigma`` a scan starts from.
SIGMA_CEILING = 0.999
#: Smallest ``|1 - rho|`` a verdict rests on. A loop sampled far faster than its dynamics has
#: poles ``1 - O(Ts lambda)``: on the paper's arm ``1 - rho = 5 Ts`` is exact to 3 digits down
#: to ``Ts = 1e-12`` s and lost in the rounding of the eigenvalues at ``1e-13`` s (``rho``
#: then reads above 1 for every controller); below this margin the spectral radius cannot be
#: told from 1 in double precision (100 times the error measured at ``1e-12``), so
#: ``Ts |lambda|_slowest`` must exceed about ``1e-10``.
RHO_RESOLUTION = 1e-10


def resolved(rho: float) -> bool:
    """Whether the spectral radius ``rho`` can be told from 1 (:data:`RHO_RESOLUTION`)."""
    return not abs(1.0 - rho) < RHO_RESOLUTION


def unresolved_reason(rho: float, sample_period: float) -> str:
    """Why a verdict at ``rho`` is not given, with the rule."""
    return (
        f"cannot be resolved in double precision at Ts = {sample_period:.3g} s (spectral radius "
        f"1 {'-' if rho <= 1 else '+'} {abs(1 - rho):.2g}: |1 - rho| must be >= "
        f"{RHO_RESOLUTION:g}, that is Ts times the slowest decay rate of the loop)"
    )


def _interconnect(
    blocks: Sequence[DigitalBlock], n: int
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """``(A_cl, Y, names)``: the closed loop ``x+ = A_cl x`` and every output ``y = Y x``.

    Every signal is an ``n``-vector produced by exactly one block; ``names`` lists them in the
    order of ``y``.
    """
    names = [name for b in blocks for name in b.outputs]
    where = {name: i for i, name in enumerate(names)}
    nx = sum(b.A.shape[0] for b in blocks)
    nv = n * sum(len(b.inputs) for b in blocks)
    ny = n * len(names)
    Ax, Bv = np.zeros((nx, nx)), np.zeros((nx, nv))
    Cx, Dv, P = np.zeros((ny, nx)), np.zeros((ny, nv)), np.zeros((nv, ny))
    ix = iv = iy = 0
    for b in blocks:
        k, m, p = b.A.shape[0], n * len(b.inputs), n * len(b.outputs)
        Ax[ix : ix + k, ix : ix + k] = b.A
        Bv[ix : ix + k, iv : iv + m] = b.B
        Cx[iy : iy + p, ix : ix + k] = b.C
        Dv[iy : iy + p, iv : iv + m] = b.D
        for j, name in enumerate(b.inputs):
            row, col = iv + n * j, n * where[name]
            P[row : row + n, col : col + n] = np.eye(n)
        ix, iv, iy = ix + k, iv + m, iy + p
    Y = np.linalg.solve(np.eye(ny) - Dv @ P, Cx)
    return Ax + Bv @ P @ Y, Y, names


def _plant_block(loop: LinearLoop, T: float) -> DigitalBlock:
    """The plant ``M q'' = u`` under the held ``u`` over ``T`` (exact), states ``(q, q')``; behind
    the loop's actuator lag (:attr:`~imdob.loop.linear.LinearLoop.lag`) ``M q'' = a``, ``a' =
    (u - a) / T_a``, states ``(q, q', a)``, by the matrix exponential of the augmented system."""
    n = loop.n
    eye, zero = np.eye(n), np.zeros((n, n))
    m_inv = np.linalg.inv(loop.M)
    if loop.lag is None:
        return DigitalBlock(
            np.block([[eye, T * eye], [zero, eye]]),
            np.vstack([T * T / 2 * m_inv, T * m_inv]),
            np.eye(2 * n),
            np.zeros((2 * n, n)),
            ("u",),
            ("q", "w"),
        )
    rate = np.diag(1.0 / np.asarray(loop.lag))
    augmented = np.zeros((4 * n, 4 * n))  # [[A_c, B_c], [0, 0]] on (q, q', a, u)
    augmented[:n, n : 2 * n] = eye
    augmented[n : 2 * n, 2 * n : 3 * n] = m_inv
    augmented[2 * n : 3 * n, 2 * n :] = np.hstack([-rate, rate])
    step = expm(augmented * T)
    return DigitalBlock(
        step[: 3 * n, : 3 * n],
        step[: 3 * n, 3 * n :],
        np.eye(2 * n, 3 * n),
        np.zeros((2 * n, n)),
        ("u",),
        ("q", "w"),
    )


@dataclass(frozen=True, eq=False)
class DigitalLoop:
    """The discrete closed loop of a :class:`LinearLoop` under a digital controller.

    Parameters
    ----------
    loop : LinearLoop
        ``M``, ``M-bar`` at ``q*``, gains and the observers.
    sample_period : float
        ``Ts`` [s].
    controller : str or Observer
        ``"ct"``, the name of one of the loop's observers (:meth:`LinearLoop.observer`: the
        loop's instance, so :meth:`replace` of the loop changes it too) or an observer
        instance (:func:`~imdob.digital.controller.check_controller`).
    method : {"zoh", "tustin", "euler"}
    delay : {0, 1}
    velocity : {"exact", "difference"}
    velocity_cutoff : float
        Low-pass cut-off on the measured ``q'`` [Hz], ``0`` for none.

    Examples
    --------
    >>> im = InternalModel.design([0, 2, 3, 5], sigma=0.01)
    >>> observers = (InternalModelObserver(50, im), ChenObserver(1000))
    >>> loop = LinearLoop.siso(1.0, 1.0, kp=45, kd=10, observers=observers)
    >>> DigitalLoop(loop, 2e-4).stable, DigitalLoop(loop, 3e-4).stable
    (True, False)
    """

    loop: LinearLoop
    sample_period: float
    controller: Controller = "proposed"
    method: str = "zoh"
    delay: int = 0
    velocity: str = "exact"
    velocity_cutoff: float = 0.0

    def __post_init__(self) -> None:
        require_positive("sample_period", self.sample_period)
        if check_controller(self.controller) != CT:
            self.loop.observer(self.controller)  # a name the loop lacks: one line now
        DISCRETIZATIONS.check(self.method)
        VELOCITY_SOURCES.check(self.velocity)
        if self.delay not in (0, 1):
            raise InputError.rule("delay", "be 0 or 1 (samples)", self.delay)

    @classmethod
    def from_settings(
        cls,
        loop: LinearLoop,
        settings: DigitalSettings,
        controller: Controller = "proposed",
        **changes: Any,
    ) -> DigitalLoop:
        """The loop with the sample period, method, delay and velocity source of ``settings``.

        Parameters
        ----------
        loop : LinearLoop
        settings : DigitalSettings
        controller : str or Observer
            ``"ct"``, one of the loop's observers by name, or an observer instance.
        **changes
            Fields to override (``sample_period``, ``method``, ``delay``, ...).

        Returns
        -------
        DigitalLoop
        """
        fields = {
            "sample_period": settings.sample_period,
            "method": settings.method,
            "delay": settings.delay,
            "velocity": settings.velocity,
            "velocity_cutoff": settings.velocity_cutoff,
        }
        return cls(loop, controller=controller, **{**fields, **changes})

    def replace(self, **changes: Any) -> DigitalLoop:
        """A copy with some fields changed.

        Parameters
        ----------
        **changes
            Fields of :class:`DigitalLoop` (``sample_period``, ``loop``, ...).

        Returns
        -------
        DigitalLoop
        """
        return dataclasses.replace(self, **changes)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.loop.n

    @property
    def observer(self) -> Observer | None:
        """The controller's observer (``None`` for computed torque alone)."""
        if isinstance(self.controller, str) and self.controller == CT:
            return None
        return self.loop.observer(self.controller)

    @property
    def controller_name(self) -> str:
        """``"ct"`` or the observer's name."""
        return controller_name(self.controller)

    def _blocks(self) -> list[DigitalBlock]:
        """Plant, hold, sensors and controller, in the order of the state vector."""
        loop, n, T = self.loop, self.loop.n, self.sample_period
        method = DISCRETIZATIONS[self.method]
        eye, zero = np.eye(n), np.zeros((n, n))
        Mb = loop.M_bar
        blocks = [_plant_block(loop, T)]
        if self.delay:
            blocks.append(DigitalBlock(zero, eye, eye, zero, ("tau",), ("u",)))
        else:
            blocks.append(DigitalBlock.static(eye, ("tau",), ("u",)))
        source = "w"
        if self.velocity == "difference":
            blocks.append(DigitalBlock(zero, eye, -eye / T, eye / T, ("q",), ("w_difference",)))
            source = "w_difference"
        if self.velocity_cutoff > 0:
            S = 2 * math.pi * self.velocity_cutoff * T * eye
            blocks.append(DigitalBlock.lowpass(method, S, source, "w_m"))
        else:
            blocks.append(DigitalBlock.static(eye, (source,), ("w_m",)))
        observer = self.observer
        if observer is None:
            outer = np.hstack([-loop.kp * Mb, -loop.kd * Mb])
            return [*blocks, DigitalBlock.static(outer, ("q", "w_m"), ("tau",))]
        return blocks + observer.digital_blocks(loop, method, T)

    @cached_property
    def _closed(self) -> tuple[np.ndarray, np.ndarray, list[str]]:
        return _interconnect(self._blocks(), self.n)

    @property
    def matrix(self) -> np.ndarray:
        """The closed-loop state matrix ``A_cl`` (states: ``q``, ``q'`` first, then the rest)."""
        return self._closed[0]

    def poles(self) -> np.ndarray:
        """Eigenvalues of :attr:`matrix` (the discrete closed-loop poles ``z``)."""
        return np.linalg.eigvals(self.matrix)

    @cached_property
    def spectral_radius(self) -> float:
        """``max |z|`` over the closed-loop poles; the loop is stable when it is below 1.

        ``inf`` when the state matrix is not finite (a loop so far past its limit that the
        discretized blocks overflow).
        """
        if not np.all(np.isfinite(self.matrix)):
            return math.inf
        return float(np.max(np.abs(self.poles())))

    @property
    def stable(self) -> bool:
        """Whether :attr:`spectral_radius` is below 1."""
        return self.spectral_radius < 1.0

    @property
    def resolved(self) -> bool:
        """Whether :attr:`spectral_radius` can be told from 1 (:func:`resolved`)."""
        return resolved(self.spectral_radius)

    def _output_rows(self, name: str) -> np.ndarray:
        _, Y, names = self._closed
        i = self.n * names.index(name)
        return Y[i : i + self.n]

    def error_response(self, omega: Sequence[float] | np.ndarray) -> np.ndarray:
        """``e / tau_d`` at the samples for a continuous sinusoidal ``tau_d`` at ``omega``.

        Over a sample the disturbance ``tau_d(t) = d e^{j w t}`` moves the plant by ``e^{j w k
        Ts} Gamma(w) d`` with ``Gamma = M^-1 (Ts^2 phi_2(x), Ts phi_1(x))``, ``x = j w Ts``,
        ``phi_1(x) = (e^x - 1) / x``, ``phi_2(x) = (e^x - 1 - x) / x^2`` (the integrals of the
        double integrator against ``e^{j w s}``, by their series for small ``x``), so at steady
        state ``e_k = H(w) d e^{j w k Ts}`` with ``H = -[I 0] (e^{j w Ts} I - A_cl)^-1 [Gamma;
        0]``.

        Parameters
        ----------
        omega : array_like
            Frequencies [rad/s], ``>= 0``.

        Returns
        -------
        ndarray, shape (len(omega), n, n), complex
        """
        n, T = self.n, self.sample_period
        A = self.matrix
        m_inv = np.linalg.inv(self.loop.M)
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        phi = np.array([_phi12(1j * x * T) for x in w]).reshape(-1, 2, 1, 1)
        gamma = np.zeros((w.size, A.shape[0], n), dtype=complex)
        gamma[:, :n], gamma[:, n : 2 * n] = T * T * phi[:, 1] * m_inv, T * phi[:, 0] * m_inv
        z = np.exp(1j * w * T)[:, None, None]
        x = np.linalg.solve(z * np.eye(A.shape[0]) - A, gamma)  # one batched solve
        return -x[:, :n]

    def notch_depths(self, omega: Sequence[float] | np.ndarray) -> np.ndarray:
        """``||e / tau_d||`` (largest singular value) of :meth:`error_response`.

        Parameters
        ----------
        omega : array_like
            Frequencies [rad/s].

        Returns
        -------
        ndarray, shape (len(omega),)
            [rad/(N m)].
        """
        return np.linalg.svd(self.error_response(omega), compute_uv=False)[:, 0]

    def state_space(self) -> control.StateSpace:
        """The closed loop as a discrete python-control system (``dt = Ts``).

        Input ``tau_d`` (held over each sample, like the torque), outputs ``e = qd - q`` (with
        ``qd = 0``) and the commanded torque ``tau``.

        Returns
        -------
        control.StateSpace
        """
        n, T = self.n, self.sample_period
        m_inv = np.linalg.inv(self.loop.M)
        B = np.zeros((self.matrix.shape[0], n))
        B[: 2 * n] = np.vstack([T * T / 2 * m_inv, T * m_inv])
        C = np.vstack([-self._output_rows("q"), self._output_rows("tau")])
        return control.ss(
            self.matrix,
            B,
            C,
            np.zeros((2 * n, n)),
            dt=T,
            inputs=signal_names("tau_d", n),
            outputs=signal_names("e", n) + signal_names("tau", n),
            name=f"digital_{self.controller_name}_{self.method}",
        )


def _phi12(x: complex) -> tuple[complex, complex]:
    """``((e^x - 1) / x, (e^x - 1 - x) / x^2)``, by 20 terms of their series for ``|x| < 1/2``."""
    if abs(x) >= 0.5:
        e = np.exp(x)
        return (e - 1) / x, (e - 1 - x) / (x * x)
    phi1 = phi2 = 0j
    t1, t2 = 1.0 + 0j, 0.5 + 0j  # x^k / (k + 1)! and x^k / (k + 2)!
    for k in range(20):
        phi1, phi2 = phi1 + t1, phi2 + t2
        t1, t2 = t1 * x / (k + 2), t2 * x / (k + 3)
    return phi1, phi2


def internal_model_observer(loop: LinearLoop) -> InternalModelObserver:
    """The loop's internal-model observer (``"proposed"``): the one whose ``sigma`` the
    functions of ``sigma`` here vary (one line if the loop has none)."""
    return loop.internal_model_observer(InternalModelObserver.name)


def with_sigma(loop: LinearLoop, sigma: float) -> LinearLoop:
    """``loop`` with its internal-model observer redesigned for another ``sigma`` (same
    frequencies and ``alpha`` coefficients; :func:`internal_model_observer`).

    Parameters
    ----------
    loop : LinearLoop
    sigma : float
        ``0 < sigma < 1``, ``sigma^nu`` representable.

    Returns
    -------
    LinearLoop
    """
    observer = internal_model_observer(loop)
    im = observer.internal_model
    sigma = validate_sigma(sigma, im.nu)
    design = InternalModel.design(im.disturbance.frequencies, sigma, alpha=im.alpha)
    return loop.with_observer(observer.replace(internal_model=design))


@dataclass(frozen=True)
class Boundary:
    """A stability boundary: ``sample_period_limit`` or ``sigma_min``.

    Attributes
    ----------
    parameter : {"sample_period", "sigma"}
    value : float or None
        The boundary: the largest stable ``Ts`` [s] or the smallest stable ``sigma``. ``0.0``
        for a period limit when the loop is unstable however fast it samples; ``None`` when no
        boundary was found (stable over the whole scan, or no stable ``sigma``).
    status : {"found", "unstable", "stable", "unresolved"}
        ``found``; ``unstable`` (no stable value in the scan); ``stable`` (stable over the whole
        scan, the boundary lies beyond it).
    reason : str
        One sentence.
    upper : float or None
        For ``sigma``: the upper end of the stable interval (``None``: stable up to 0.999).
    evaluations : int
        Closed loops built and their spectral radii computed.
    """

    parameter: str
    value: float | None
    status: str
    reason: str
    upper: float | None = None
    evaluations: int = 0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return dataclasses.asdict(self)


def _zeta_time_constant(observer: Observer, loop: LinearLoop) -> float:
    """``sigma min eig(D^-1 M-bar D^-1)``, ``D = K^(1/2)``: the internal-model observer's zeta
    filter (``M-bar^-1 K`` is similar to ``(D^-1 M-bar D^-1)^-1``; ``sigma min eig(M-bar) / mu``
    for one ``mu``)."""
    assert isinstance(observer, InternalModelObserver)
    d = np.sqrt(observer.joint_gains(loop.n))
    return observer.sigma * float(np.linalg.eigvalsh(loop.M_bar / np.outer(d, d))[0])


def _chen_time_constant(observer: Observer, loop: LinearLoop) -> float:
    """``1 / rho(X M-bar^-1)``: Chen's ``d-hat' = X M-bar^-1 (d - d-hat)``."""
    assert isinstance(observer, ChenObserver)
    L = observer.gain(loop.n) @ np.linalg.inv(loop.M_bar)
    return 1.0 / float(np.max(np.abs(np.linalg.eigvals(L))))


#: The fastest continuous time constant of an observer class in closed form (where a scan
#: over ``Ts`` starts); a class not listed gets the general rule of :func:`fast_time_constant`.
TIME_CONSTANTS: dict[type[Observer], Callable[[Observer, LinearLoop], float]] = {
    InternalModelObserver: _zeta_time_constant,
    ChenObserver: _chen_time_constant,
}


def fast_time_constant(loop: LinearLoop, controller: Controller) -> float:
    """The fastest continuous time constant of the loop [s] (where a scan over ``Ts`` starts).

    ``1 / (kd rho(M^-1 M-bar))`` for computed torque; for an observer its entry of
    :data:`TIME_CONSTANTS` (``sigma min eig(M-bar) / mu``, the ``zeta`` filter, for the
    internal-model observer; ``1 / rho(X M-bar^-1)`` for Chen's), else the smaller of computed
    torque's and ``1 / rho(A)`` of the observer's state matrix at ``q*``
    (:meth:`~imdob.observer.base.Observer.linear_system`).

    Parameters
    ----------
    loop : LinearLoop
    controller : str or Observer
        ``"ct"``, one of the loop's observers by name, or an observer instance.

    Returns
    -------
    float
    """
    controller = check_controller(controller)
    if isinstance(controller, str) and controller == CT:
        rate = np.max(np.abs(np.linalg.eigvals(np.linalg.solve(loop.M, loop.M_bar))))
        return 1.0 / (loop.kd * float(rate))
    observer = loop.observer(controller)
    closed_form = TIME_CONSTANTS.get(type(observer))
    if closed_form is not None:
        return closed_form(observer, loop)
    outer = fast_time_constant(loop, CT)
    A = observer.linear_system(loop).A
    fastest = float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0
    return min(outer, 1.0 / fastest) if fastest > 0 else outer


def _log_radius(dl: DigitalLoop) -> float:
    return math.log(dl.spectral_radius)


def sample_period_limit(
    loop: LinearLoop,
    settings: DigitalSettings | None = None,
    controller: Controller = "proposed",
    *,
    rtol: float = 1e-9,
    span: float = 1e4,
    start: float | None = None,
    **changes: Any,
) -> Boundary:
    """The largest stable sample period of the loop (module docstring).

    Parameters
    ----------
    loop : LinearLoop
        The linearised arm (per joint: :meth:`LinearLoop.joint`; coupled: the whole loop).
    settings : DigitalSettings, optional
        Method, delay and velocity source (default :class:`DigitalSettings`).
    controller : str or Observer
        ``"ct"``, one of the loop's observers by name, or an observer instance.
    rtol : float
        Relative accuracy of the boundary.
    span : float
        The scan stops at ``span`` times :func:`fast_time_constant`.
    start : float, optional
        Where the upward scan starts [s] (default: :func:`fast_time_constant` / 16); a good
        guess below the boundary saves evaluations (:func:`imdob.digital.analysis.limit_curves`
        passes the previous point's).
    **changes
        Overrides of :meth:`DigitalLoop.from_settings` (``method``, ``delay``, ...).

    Returns
    -------
    Boundary
        ``parameter = "sample_period"``.

    Examples
    --------
    >>> im = InternalModel.design([0, 2, 3, 5], sigma=0.01)
    >>> loop = LinearLoop.siso(1.0, 1.0, kp=45, kd=10, observers=(InternalModelObserver(50, im),))
    >>> b = sample_period_limit(loop)
    >>> round(b.value * 50 / 0.01, 4)    # in units of sigma m-bar / mu
    1.3831
    """
    settings = DigitalSettings() if settings is None else settings
    base = DigitalLoop.from_settings(loop, settings, controller, sample_period=1.0, **changes)
    count = 0

    def f(T: float) -> float:
        nonlocal count
        count += 1
        return _log_radius(base.replace(sample_period=T))

    fast = fast_time_constant(loop, controller)
    floor = fast / 100
    while not resolved(base.replace(sample_period=floor).spectral_radius):
        floor *= SCAN_FACTOR  # rounding, not the design: start where rho is resolved
        count += 1
        if floor > span * fast:
            return Boundary(
                "sample_period",
                None,
                "unresolved",
                unresolved_reason(base.replace(sample_period=floor).spectral_radius, floor),
                evaluations=count,
            )
    if f(floor) >= 0:
        return Boundary(
            "sample_period",
            0.0,
            "unstable",
            f"unstable however fast it samples (already at Ts = {floor:.3g} s): the continuous "
            "loop with these sensors and filters is not stable",
            evaluations=count,
        )
    low = floor
    period = fast / 16 if start is None else max(start, floor)
    while period <= span * fast:
        if f(period) >= 0:
            value = brentq(f, low, period, xtol=rtol * low, rtol=rtol)
            return Boundary(
                "sample_period",
                float(value),
                "found",
                f"the loop loses stability at Ts = {value:.6g} s ({1 / value:.6g} Hz)",
                evaluations=count,
            )
        low, period = period, period * SCAN_FACTOR
    return Boundary(
        "sample_period",
        None,
        "stable",
        f"stable for every Ts up to {low:.3g} s",
        evaluations=count,
    )


def sigma_min(
    loop: LinearLoop,
    settings: DigitalSettings | None = None,
    *,
    rtol: float = 1e-9,
    **changes: Any,
) -> Boundary:
    """The smallest ``sigma`` for which the loop of its internal-model observer
    (:func:`internal_model_observer`) is stable at the sample period.

    Parameters
    ----------
    loop : LinearLoop
    settings : DigitalSettings, optional
        Sample period, method, delay, velocity source (default :class:`DigitalSettings`).
    rtol : float
        Relative accuracy.
    **changes
        Overrides of :meth:`DigitalLoop.from_settings`.

    Returns
    -------
    Boundary
        ``parameter = "sigma"``, with ``upper`` the top of the stable interval
        (:func:`sigma_boundary`).

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> b = sigma_min(LinearLoop.from_scenario(load_scenario()), DigitalSettings())
    >>> b.status, round(b.value, 4)
    ('found', 0.1516)
    """
    settings = DigitalSettings() if settings is None else settings
    base = DigitalLoop.from_settings(loop, settings, "proposed", **changes)
    return sigma_boundary(
        lambda sigma: base.replace(loop=with_sigma(loop, sigma)),
        internal_model_observer(loop).internal_model.nu,
        rtol,
        sigma_floor(loop, base.sample_period),
    )


def sigma_floor(loop: LinearLoop, sample_period: float) -> float:
    """Where a scan over ``sigma`` stops: below it the internal-model observer's gain per
    sample, ``Ts (mu / sigma) / m``, exceeds 1000 in every direction of ``M-bar`` (also Chen's,
    with ``c = mu / sigma``), and no discretization is stable.

    Parameters
    ----------
    loop : LinearLoop
    sample_period : float

    Returns
    -------
    float
    """
    d = np.sqrt(internal_model_observer(loop).joint_gains(loop.n))  # per-joint: D^-1 M-bar D^-1
    return 1e-3 * sample_period / float(np.linalg.eigvalsh(loop.M_bar / np.outer(d, d))[-1])


def sigma_boundary(
    build: Callable[[float], DigitalLoop], nu: int, rtol: float = 1e-9, floor: float = 0.0
) -> Boundary:
    """The stable interval of ``build(sigma)`` found scanning ``sigma`` down from 0.999.

    ``sigma`` is divided by 1.25 until the loop is stable and on until it is not; both ends of
    that stable interval are refined by Brent's method on ``log rho``. A spectral radius that
    cannot be told from 1 (:func:`resolved`) is no verdict: the scan goes on past it above the
    interval and ends with status ``"unresolved"`` (and the rule) below it.

    Parameters
    ----------
    build : callable
        ``build(sigma) -> DigitalLoop``.
    nu : int
        Order of the internal model (``sigma^nu`` must stay a normal double).
    rtol : float
        Relative accuracy.
    floor : float
        The scan stops below it (and below the smallest ``sigma`` with ``sigma^nu``
        representable).

    Returns
    -------
    Boundary
        ``parameter = "sigma"``: ``value`` the lower end, ``upper`` the upper end (``None``
        when stable at 0.999).
    """
    floor = max(floor, 1.01 * np.finfo(float).tiny ** (1.0 / nu))
    T = build(SIGMA_CEILING).sample_period
    count = 0

    def radius(sigma: float) -> float:
        nonlocal count
        count += 1
        return build(sigma).spectral_radius

    def f(sigma: float) -> float:
        return math.log(radius(sigma))

    def refine(a: float, b: float) -> float:
        return float(brentq(f, a, b, xtol=rtol * min(a, b), rtol=rtol))

    sigma, above, upper, seen = SIGMA_CEILING, None, None, None
    while True:  # down to a stable sigma; an unresolved rho is no verdict either way
        rho = radius(sigma)
        if resolved(rho) and rho < 1:
            break
        above, seen = (sigma, seen) if resolved(rho) else (above, rho)
        sigma /= SCAN_FACTOR
        if sigma < floor:
            if seen is not None:  # no stable sigma, but no verdict where rho was unresolved
                return Boundary(
                    "sigma",
                    None,
                    "unresolved",
                    f"no sigma in [{floor:.2g}, {SIGMA_CEILING}] is shown stable: where it is not "
                    f"unstable, the loop {unresolved_reason(seen, T)}",
                    evaluations=count,
                )
            return Boundary(
                "sigma",
                None,
                "unstable",
                f"unstable for every sigma in [{floor:.2g}, {SIGMA_CEILING}] at Ts = {T:.6g} s",
                evaluations=count,
            )
    if above is not None:
        upper = refine(sigma, above)
    while True:
        lower = sigma / SCAN_FACTOR
        if lower < floor:
            return Boundary(
                "sigma",
                None,
                "stable",
                f"stable down to sigma = {sigma:.3g}, where the scan stops",
                upper=upper,
                evaluations=count,
            )
        rho = radius(lower)
        if not resolved(rho):
            return Boundary(
                "sigma",
                None,
                "unresolved",
                f"stable down to sigma = {sigma:.3g}; below, {unresolved_reason(rho, T)}",
                upper=upper,
                evaluations=count,
            )
        if rho >= 1:
            value = refine(lower, sigma)
            return Boundary(
                "sigma",
                value,
                "found",
                f"the loop is stable for sigma >= {value:.6g} at Ts = {T:.6g} s",
                upper=upper,
                evaluations=count,
            )
        sigma = lower
