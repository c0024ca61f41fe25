"""The exported discrete controllers as Python objects: ``reset()`` and ``step(...)``.

:class:`InternalModelStep` (below) and :class:`AccelerationStep` (the ``dob`` and ``eso``
observers' chains) share the step's signature ``step(q, dq, qd, dqd, ddqd, M_bar, N_bar) ->
(tau, u)``; :func:`step_from_dict` rebuilds either from its parameters.

:class:`InternalModelStep` is the proposed observer's digital law (docs/theory.md, section 10)
as the host of a real arm runs it, one call per sample period ``Ts``:

1. outer loop (eq. 4): ``v = qd'' + kp (qd - q) + kd (qd' - q')``;
2. the zeta low-pass ``zeta' = (1 / sigma) M-bar(q)^-1 K (q' - zeta)``, ``K = diag(mu_i)``
   (one gain per joint; the paper's scalar ``mu`` is ``mu_i = mu``), discretized with
   ``S = (Ts / sigma) M-bar(q_k)^-1 K``. ``S`` is similar to the symmetric ``(Ts / sigma)
   (K^-1/2 M-bar K^-1/2)^-1``: with ``K^-1/2 M-bar K^-1/2 = V diag(lambda_i) V^T`` every
   function of ``S`` is ``K^-1/2 V diag(f(s_i)) V^T K^1/2`` with ``s_i = Ts / (sigma
   lambda_i)`` and each mode's scalar ``psi(s), phi(s)`` of the method (:data:`MODES`):
   ``x = Psi (xi - q')`` (``= zeta_k - q'_k``), ``xi+ = q' + Phi x``; ``xi(0) = q'(0)`` (the
   filter starts at rest);
3. ``r = M-bar v + (K / sigma) x``: ``tau_r - tau_p-hat`` (``N-bar`` cancels);
4. per joint the discrete ``C(s) = 1 / (1 - Q_chi)`` in the well-conditioned ``eta``
   coordinates, ``(Ad, Bd, Cd, Dd)``, in the conditioning (Hanus) form with the saturation:
   ``tau = Cd eta + Dd r``, ``u = sat(tau)``, ``eta+ = Ad eta + Bd (r + (u - tau) / Dd)``;
   ``eta(0) = 0``.

The sampled-data simulation runs exactly these objects on its generic path (the observers'
``digital_law`` is a thin wrapper over their ``digital_step``, :func:`step_law`; the paper arm's
float laws, :data:`imdob.digital.simulate.FAST_LAWS`, are the same arithmetic to round-off);
the C code of :mod:`imdob.export.c_code` is the same arithmetic with a cyclic Jacobi
eigen-solver in place of LAPACK's ``eigh`` and a Cholesky solve in place of LAPACK's
``solve``.

This module is in the observers' layer (it imports only NumPy and the saturation).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from imdob.errors import InputError
from imdob.observer.base import DigitalContext, Law, Vector
from imdob.observer.saturation import saturation

#: ``psi(s), phi(s)`` of the scalar low-pass ``x' = (s / Ts)(u - x)`` per discretization:
#: ``x_k = u_k + psi (xi_k - u_k)``, ``xi_k+1 = u_k + phi (x_k - u_k)`` (the diagonal case of
#: :mod:`imdob.digital.methods`).
MODES: dict[str, Callable[[float], tuple[float, float]]] = {
    "zoh": lambda s: (1.0, math.exp(-s)),
    "tustin": lambda s: (1.0 / (1.0 + s / 2.0), 1.0 - s / 2.0),
    "euler": lambda s: (1.0, 1.0 - s),
}


class ExportedStep(ABC):
    """What every exported step shares: the outer loop, the saturation, the parameters.

    Subclasses set :attr:`kind`, :attr:`uses_bias` and :attr:`PARAMETERS` (their constructor's
    arguments after ``sample_period, method, kp, kd``, before ``torque_limits``) and implement
    :meth:`reset` and :meth:`advance`.

    Parameters
    ----------
    sample_period : float
        ``Ts`` [s].
    method : {"zoh", "tustin", "euler"}
    kp, kd : float
        Outer-loop gains [1/s^2], [1/s].
    torque_limits : sequence of float, optional
        ``|u_i| <= limit_i`` [N m]; ``None``: no saturation.
    """

    #: ``parameters["kind"]`` of the export.
    kind: ClassVar[str]
    #: Whether :meth:`step` reads ``N-bar``.
    uses_bias: ClassVar[bool]
    #: The constructor's own arguments, the keys of :meth:`to_dict` besides the common ones.
    PARAMETERS: ClassVar[tuple[str, ...]]
    #: Every step has a per-joint block whose output row ``C`` is ``(n, nu)``.
    C: np.ndarray

    def __init__(
        self,
        sample_period: float,
        method: str,
        kp: float,
        kd: float,
        torque_limits: Sequence[float] | None = None,
    ) -> None:
        if method not in MODES:
            raise InputError.rule("method", f"be one of {', '.join(MODES)}", method)
        self.sample_period, self.method = float(sample_period), method
        self.kp, self.kd = float(kp), float(kd)
        self.torque_limits = None if torque_limits is None else tuple(map(float, torque_limits))
        self._sat = saturation(self.torque_limits)

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.C.shape[0])

    @property
    def nu(self) -> int:
        """States of the per-joint block (``C(s)``, the chain)."""
        return int(self.C.shape[1])

    @abstractmethod
    def reset(self) -> None:
        """Back to the initial state."""

    @abstractmethod
    def advance(
        self, w: np.ndarray, v: np.ndarray, M: np.ndarray, N: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(tau, u)`` of one sample from the measured rate ``w``, the outer loop's ``v``,
        ``M-bar`` and ``N-bar``; the state advances with ``u``."""

    def step(
        self,
        q: ArrayLike,
        dq: ArrayLike,
        qd: ArrayLike,
        dqd: ArrayLike,
        ddqd: ArrayLike,
        M_bar: ArrayLike,
        N_bar: ArrayLike | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """One sample: ``(tau, u)`` from the measured ``q``, ``q'``, the reference and the
        host's ``M-bar(q)``, ``N-bar(q, q')``.

        Parameters
        ----------
        q, dq : sequence of float
            Measured angles [rad] and rates [rad/s], ``(n,)``.
        qd, dqd, ddqd : sequence of float
            Reference and its two derivatives at this sample, ``(n,)``.
        M_bar : array_like, shape (n, n)
            The nominal inertia at ``q`` [kg m^2], symmetric positive definite.
        N_bar : sequence of float, optional
            The nominal Coriolis and gravity torque [N m]; read only when :attr:`uses_bias`.

        Returns
        -------
        tau, u : ndarray, shape (n,)
            The computed torque and ``sat(tau)`` [N m]; the state advances with ``u``.
        """
        angles, w = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        v = np.asarray(ddqd) + self.kp * (np.asarray(qd) - angles) + self.kd * (np.asarray(dqd) - w)
        N = np.asarray(N_bar, dtype=float) if self.uses_bias else None
        return self.advance(w, v, np.asarray(M_bar, dtype=float), N)

    def to_dict(self) -> dict[str, Any]:
        """The parameters, JSON-ready (:meth:`from_dict` of it gives the same step)."""
        own = {name: getattr(self, name) for name in self.PARAMETERS}
        return {
            "kind": self.kind,
            "sample_period": self.sample_period,
            "method": self.method,
            "kp": self.kp,
            "kd": self.kd,
            **{k: x.tolist() if isinstance(x, np.ndarray) else x for k, x in own.items()},
            "torque_limits": None if self.torque_limits is None else list(self.torque_limits),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ExportedStep:
        """The step from :meth:`to_dict`'s keys (e.g. read back from the exported JSON)."""
        keys = ("sample_period", "method", "kp", "kd", *cls.PARAMETERS)
        missing = [k for k in keys if k not in data]
        if missing:
            raise InputError.rule("controller parameters", "have every key", missing[0])
        build: Callable[..., ExportedStep] = cls  # each subclass has its own arguments
        return build(*(data[k] for k in keys), torque_limits=data.get("torque_limits"))


class InternalModelStep(ExportedStep):
    """The proposed observer's discrete controller for ``n`` joints (module docstring).

    Parameters
    ----------
    sample_period, method, kp, kd
        As for :class:`ExportedStep`.
    sigma : float
        Time-scale parameter.
    gains : sequence of float
        ``mu_i`` per joint [N m s / rad per unit of ``M-bar``], each ``> 0``.
    A, B, C, D : array_like
        The discrete ``C(s)`` of each joint: ``(n, nu, nu)``, ``(n, nu)``, ``(n, nu)``,
        ``(n,)`` (input ``r``, output ``tau``, both [N m]).
    torque_limits
        As for :class:`ExportedStep`.

    Examples
    --------
    >>> step = InternalModelStep(1e-3, "zoh", 100.0, 20.0, 0.01, [50.0], [[[1.0]]], [[1e-3]],
    ...                          [[1.0]], [1.0])
    >>> tau, u = step.step([0.0], [0.0], [0.0], [0.0], [1.0], [[2.0]])
    >>> tau.tolist()  # M-bar qd'' at rest
    [2.0]
    """

    kind: ClassVar[str] = "internal_model"
    uses_bias: ClassVar[bool] = False  # N-bar cancels in this law
    PARAMETERS: ClassVar[tuple[str, ...]] = ("sigma", "gains", "A", "B", "C", "D")

    def __init__(
        self,
        sample_period: float,
        method: str,
        kp: float,
        kd: float,
        sigma: float,
        gains: Sequence[float],
        A: Any,
        B: Any,
        C: Any,
        D: Any,
        torque_limits: Sequence[float] | None = None,
    ) -> None:
        super().__init__(sample_period, method, kp, kd, torque_limits)
        self.sigma = float(sigma)
        self.gains = np.array(gains, dtype=float)
        n = self.gains.size
        self.A, self.B = np.array(A, dtype=float), np.array(B, dtype=float)
        self.C, self.D = np.array(C, dtype=float), np.array(D, dtype=float)
        nu = self.B.shape[-1] if self.B.ndim == 2 else -1
        for name, shape in {"A": (n, nu, nu), "B": (n, nu), "C": (n, nu), "D": (n,)}.items():
            if getattr(self, name).shape != shape:
                raise InputError.rule(name, f"have shape {shape}", getattr(self, name).shape)
        if not np.all(self.gains > 0):
            raise InputError.rule("gains", "be > 0", self.gains.tolist())
        self._mode = MODES[method]
        self._identity_psi = method != "tustin"  # psi = 1 for every mode
        self._root = np.sqrt(self.gains)  # K^1/2
        self._rate = self.gains / self.sigma  # K / sigma
        self.reset()

    def reset(self) -> None:
        """The initial state: ``eta = 0``, the zeta filter at rest on the first ``q'``."""
        self.eta = np.zeros((self.n, self.nu))
        self.xi: np.ndarray | None = None

    def lowpass(self, M_bar: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """``Phi`` and ``Psi`` (``None`` when it is the identity) of the zeta filter at
        ``M-bar`` (module docstring, step 2)."""
        root = self._root
        lam, V = np.linalg.eigh(M_bar / np.outer(root, root))  # K^-1/2 M-bar K^-1/2
        modes = [self._mode(self.sample_period / (self.sigma * x)) for x in lam.tolist()]
        left, right = V / root[:, None], V.T * root  # K^-1/2 V, V^T K^1/2
        phi = (left * [m[1] for m in modes]) @ right
        psi = None if self._identity_psi else (left * [m[0] for m in modes]) @ right
        return phi, psi

    def advance(
        self, w: np.ndarray, v: np.ndarray, M: np.ndarray, N: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Steps 2-4 of the module docstring (``N`` is not read: it cancels)."""
        phi, psi = self.lowpass(M)
        xi = w if self.xi is None else self.xi
        x = xi - w if psi is None else psi @ (xi - w)  # zeta - q'
        self.xi = w + phi @ x
        r = M @ v + self._rate * x  # tau_r - tau_p-hat
        tau = np.einsum("ij,ij->i", self.C, self.eta) + self.D * r
        u = np.asarray(self._sat(tau), dtype=float)
        conditioned = r + (u - tau) / self.D
        self.eta = np.einsum("ijk,ik->ij", self.A, self.eta) + self.B * conditioned[:, None]
        return tau, u


class AccelerationStep(ExportedStep):
    """The acceleration observers' discrete controller (``dob``, ``eso``) for ``n`` joints.

    Per sample, with each joint's discrete chain ``(A, B_rate, B_acc, C, D_rate, D_acc)`` from
    ``(q', b)`` to ``f-hat`` (``b = M-bar^-1 (u - N-bar)``, the nominal acceleration of the
    commanded torque; :class:`imdob.observer.dob.JointChain` discretized by the method):

    1. ``v = qd'' + kp (qd - q) + kd (qd' - q')``; at the first step ``x = rest * q'``;
    2. ``f-hat = C x + D_rate q'``, ``base = M-bar (v - f-hat) + (1 + D_acc) N-bar``;
    3. ``tau = base / (1 + D_acc)`` (Tustin's ``D_acc != 0``: ``tau`` depends on ``sat(tau)``;
       with limits each joint solves ``tau = base - D_acc sat(tau)``: free if ``|tau| <=
       limit``, else held at ``+-limit``), ``u = sat(tau)``;
    4. ``x <- A x + B_rate q' + B_acc b`` with ``b = M-bar^-1 (u - N-bar)``.

    Parameters
    ----------
    sample_period, method, kp, kd
        As for :class:`ExportedStep`.
    A : array_like, shape (n, k, k)
    B_rate, B_acc, C, rest : array_like, shape (n, k)
    D_rate, D_acc : array_like, shape (n,)
    torque_limits
        As for :class:`ExportedStep`.

    Examples
    --------
    >>> step = AccelerationStep(1e-3, "zoh", 100.0, 20.0, [[[1.0]]], [[0.0]], [[0.0]], [[0.0]],
    ...                         [0.0], [0.0], [[0.0]])
    >>> tau, u = step.step([0.0], [0.0], [0.0], [0.0], [1.0], [[2.0]], [0.5])
    >>> tau.tolist()  # M-bar qd'' + N-bar with f-hat = 0
    [2.5]
    """

    kind: ClassVar[str] = "acceleration"
    uses_bias: ClassVar[bool] = True
    A: np.ndarray
    B_rate: np.ndarray
    B_acc: np.ndarray
    D_rate: np.ndarray
    D_acc: np.ndarray
    rest: np.ndarray
    PARAMETERS: ClassVar[tuple[str, ...]] = ("A", "B_rate", "B_acc", "C", "D_rate", "D_acc", "rest")

    def __init__(
        self,
        sample_period: float,
        method: str,
        kp: float,
        kd: float,
        A: Any,
        B_rate: Any,
        B_acc: Any,
        C: Any,
        D_rate: Any,
        D_acc: Any,
        rest: Any,
        torque_limits: Sequence[float] | None = None,
    ) -> None:
        super().__init__(sample_period, method, kp, kd, torque_limits)
        values = (A, B_rate, B_acc, C, D_rate, D_acc, rest)
        for name, value in zip(self.PARAMETERS, values, strict=True):
            setattr(self, name, np.array(value, dtype=float))
        n, k = self.C.shape
        shapes = {"A": (n, k, k), "D_rate": (n,), "D_acc": (n,)}
        for name in self.PARAMETERS:
            shape = shapes.get(name, (n, k))
            if getattr(self, name).shape != shape:
                raise InputError.rule(name, f"have shape {shape}", getattr(self, name).shape)
        self.reset()

    def reset(self) -> None:
        """The initial state: the chain at rest on the first ``q'`` (``f-hat(0) = 0``)."""
        self.x: np.ndarray | None = None

    def advance(
        self, w: np.ndarray, v: np.ndarray, M: np.ndarray, N: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Steps 1-4 above after ``v`` (``N`` is required)."""
        assert N is not None  # uses_bias: step passes it
        x = self.rest * w[:, None] if self.x is None else self.x
        d = self.D_acc
        base = M @ (v - np.einsum("ij,ij->i", self.C, x) - self.D_rate * w) + N + d * N
        tau = base / (1.0 + d)
        u = np.asarray(self._sat(tau), dtype=float)
        if self.torque_limits is not None and np.any(d != 0) and np.any(u != tau):
            tau = held_torque(tau, base, d, self.torque_limits)
            u = np.asarray(self._sat(tau), dtype=float)
        b = np.linalg.solve(M, u - N)
        self.x = (
            np.einsum("ijk,ik->ij", self.A, x) + self.B_rate * w[:, None] + self.B_acc * b[:, None]
        )
        return tau, u


def held_torque(
    tau: np.ndarray, base: np.ndarray, d: np.ndarray, limits: Sequence[float]
) -> np.ndarray:
    """Each joint's solution of ``tau = base - d sat(tau)`` (Tustin's ``D_acc = d != 0``):
    ``tau`` where it is inside its limit, else the value held at ``+limit`` or ``-limit``
    (:class:`AccelerationStep`, step 3)."""
    limit = np.asarray(limits, dtype=float)
    upper, lower = base - d * limit, base + d * limit  # held at +limit, -limit
    held = np.where(upper >= limit, upper, np.where(lower <= -limit, lower, tau))
    return np.where(np.abs(tau) <= limit, tau, held)


#: The exported steps by the ``kind`` of their parameters.
STEPS: dict[str, type[ExportedStep]] = {
    cls.kind: cls for cls in (InternalModelStep, AccelerationStep)
}


def step_from_dict(data: Mapping[str, Any]) -> ExportedStep:
    """The exported step of ``data["kind"]`` (:data:`STEPS`) from its parameters."""
    kind = data.get("kind", "internal_model")
    if kind not in STEPS:
        raise InputError.rule("kind", f"be one of {', '.join(STEPS)}", kind)
    return STEPS[kind].from_dict(data)


def step_law(step: ExportedStep, context: DigitalContext) -> Law:
    """The sampled-data simulation's ``law(k, q_k, q'_k) -> (tau, u)`` of an exported step.

    ``M-bar(q_k)`` (and ``N-bar`` when the step reads it) from the context's model, the
    reference at sample ``k`` from its references; ``k = 0`` resets the step.

    Parameters
    ----------
    step : ExportedStep
    context : DigitalContext

    Returns
    -------
    callable
    """
    model, references = context.model, context.references

    def law(k: int, q: Vector, w: Vector) -> tuple[np.ndarray, np.ndarray]:
        if k == 0:
            step.reset()
        q, w = np.asarray(q, dtype=float), np.asarray(w, dtype=float)
        qd, dqd, ddqd = references[k]
        bias = model.bias(q, w) if step.uses_bias else None
        return step.step(q, w, qd, dqd, ddqd, model.inertia(q), bias)

    return law
