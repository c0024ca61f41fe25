"""The classical disturbance observer (Ohnishi; Umeno and Hori) as an observer plug-in.

The nominal inverse model and a binomial low-pass ``Q(s) = (omega_q / (s + omega_q))^r``
(docs/theory.md, section 13). On the manipulator the lumped disturbance ``d = M-bar q'' +
N-bar - tau`` is filtered in *acceleration units*, so that no derivative of ``M-bar(q)`` is
needed:

    x_0 = q'' - M-bar(q)^-1 (tau - N-bar(q, q'))  (= M-bar^-1 d),
    x_k' = omega_q (x_(k-1) - x_k),  k = 1..r,      d-hat = M-bar(q) x_r,
    tau = tau_r - d-hat = M-bar (v - x_r) + N-bar.

``q''`` is not measured: the first stage runs in ``z_1 = x_1 - omega_q q'``, ``z_1' = -omega_q
(z_1 + omega_q q') - omega_q M-bar^-1 (tau - N-bar)``. The physical state is ``(z_1, x_2, ...,
x_r)`` per joint (joint-major); it starts at rest, ``x_k(0) = 0`` (``d-hat(0) = 0``).

* Linearised at ``q*`` the law is exactly ``Q(s)`` applied to ``d`` in torque units: ``d-hat =
  Q (M-bar s^2 q - tau)``, so ``a = 1 - Q``, ``B = I``, ``H = Q M-bar s^2``; ``1 - Q`` is
  evaluated as ``(1 - p) (1 + p + ... + p^(r-1))`` with ``p = omega_q / (s + omega_q)`` and ``1
  - p = s / (s + omega_q)``, so its zero at ``s = 0`` is exact (a simple zero for every ``r``).
* In the error coordinates ``y_1 = x_1 + omega_q e2 = z_1 + omega_q qd'`` (and ``x_2..x_r``)
  the closed loop is linear apart from ``M-bar(q)``: ``y_1' = -omega_q (kp e1 + kd e2) +
  omega_q^2 e2 - omega_q y_1 + omega_q x_r``.
* Digital: each joint's chain is one linear block from ``(q', b)``, ``b = M-bar(q_k)^-1 (u_k -
  N-bar)``, discretized by the method once; the commanded ``u = sat(tau)`` drives it (with
  ``tustin`` the feedthrough makes ``tau_k`` solve ``tau = a + D sat(tau)``).

:class:`AccelerationObserver` holds what the DOB shares with the extended-state observer
(:mod:`imdob.observer.eso`): both estimate ``f = M-bar^-1 d`` through a per-joint linear
chain and apply ``tau = M-bar (v - f-hat) + N-bar``; they differ in the chain.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from imdob.errors import InputError, require_positive
from imdob.export.runtime import AccelerationStep, step_law
from imdob.observer.base import (
    DigitalBlock,
    DigitalContext,
    DiscretizationMethod,
    ErrorForm,
    Law,
    LinearObserver,
    LoopData,
    Observer,
    StateBlock,
    TableContext,
)

#: Largest filter order ``r`` (higher orders add nothing but ill-conditioned states).
MAX_ORDER = 8


@dataclass(frozen=True)
class JointChain:
    """One joint's observer ``x' = A x + b_m q' + b_u u``, ``f-hat = c x + d_m q'``.

    ``q'`` is the measured rate and ``u = M-bar^-1 (tau - N-bar)`` the nominal acceleration of
    the applied torque.

    Attributes
    ----------
    A : ndarray, shape (k, k)
    b_m, b_u, c : ndarray, shape (k,)
    d_m : float
    labels : tuple of str
        One name per state.
    """

    A: np.ndarray
    b_m: np.ndarray
    b_u: np.ndarray
    c: np.ndarray
    d_m: float
    labels: tuple[str, ...]

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C, D)`` with the inputs ``(q', u)`` and the output ``f-hat``."""
        B = np.column_stack([self.b_m, self.b_u])
        return self.A, B, self.c[None, :], np.array([[self.d_m, 0.0]])


class AccelerationObserver(Observer):
    """An observer of ``f = M-bar^-1 d`` by a per-joint linear chain (module docstring).

    ``tau = M-bar (v - f-hat) + N-bar``, ``d-hat = M-bar f-hat``; linearised ``d-hat = Q(s)
    (M-bar s^2 q - tau)`` with a scalar ``Q``. Subclasses give ``Q`` and ``1 - Q`` in exact
    form, the chain, its rest state and the error form.
    """

    #: The name of the bandwidth parameter [rad/s], the first field (``order`` is the second).
    bandwidth: ClassVar[str]
    #: The largest ``order``.
    max_order: ClassVar[int]
    export_missing: ClassVar[str] = ""
    order: int

    def __post_init__(self) -> None:
        key, name = f"observer.{self.table}", self.bandwidth
        object.__setattr__(self, name, require_positive(f"{key}.{name}", getattr(self, name)))
        if isinstance(self.order, bool) or not isinstance(self.order, int | np.integer):
            raise InputError.rule(f"{key}.order", "be an integer", self.order)
        if not 1 <= self.order <= self.max_order:
            raise InputError.rule(f"{key}.order", f"be in 1..{self.max_order}", self.order)

    @classmethod
    def from_table(
        cls, table: Mapping[str, Any], key: str, context: TableContext
    ) -> AccelerationObserver:
        """``[observer.<table>]``: the bandwidth and ``order`` (defaults: the class's)."""
        for name in table:
            if name not in cls.keys:
                raise InputError.rule(f"{key}.{name}", f"be one of {', '.join(cls.keys)}", name)
        defaults, name = cls().to_table(), cls.bandwidth
        omega = context.number(f"{key}.{name}", table.get(name, defaults[name]))
        order = table.get("order", defaults["order"])
        # cls is a subclass, a dataclass of (bandwidth, order); this base declares no __init__
        return cls(  # type: ignore[call-arg]
            require_positive(f"{key}.{name}", omega),
            context.integer(f"{key}.order", order, 1, cls.max_order),
        )

    def to_table(self) -> dict[str, Any]:
        """``{<bandwidth>: value, "order": r}``."""
        return {self.bandwidth: getattr(self, self.bandwidth), "order": self.order}

    @abstractmethod
    def filter_pair(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(Q(s), 1 - Q(s))`` at the points ``s``, each ``(N,)``, without cancellation."""

    @abstractmethod
    def chain(self) -> JointChain:
        """One joint's chain (the same in every aspect: linear, digital)."""

    @abstractmethod
    def rest_state(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """The chain's initial state ``(n, k)`` at ``q(0)``, ``q'(0)``: ``f-hat(0) = 0``."""

    # ------------------------------------------------------------------ linear
    def frequency_terms(
        self, loop: LoopData, s: np.ndarray, maps: bool = False
    ) -> dict[str, np.ndarray]:
        """``a = 1 - Q``, ``h2 = Q M-bar``, ``B = I``; ``F = Q I``, ``residual = s^2 a (M -
        M-bar)``."""
        n = loop.n
        eye = np.broadcast_to(np.eye(n), (s.size, n, n))
        q, one_minus_q = self.filter_pair(s)
        q, a = q[:, None, None], one_minus_q[:, None, None]
        terms = {"a": a, "h2": q * loop.M_bar, "B": eye}
        if maps:
            ss = s[:, None, None]
            terms |= {
                "F": q * eye,
                "Q": q * eye,
                "one_minus_Q": a * eye,
                "residual": ss**2 * a * (loop.M - loop.M_bar),
            }
        return terms

    def linear_system(self, loop: LoopData) -> LinearObserver:
        """The chains of every joint from ``(q', tau)`` at ``M-bar(q*)``: ``u = M-bar^-1 tau``,
        ``d-hat = M-bar f-hat``."""
        A, B, C, D = self._block(loop.M_bar)
        labels = self.chain().labels
        names = tuple(f"{label}[{i}]" for i in range(loop.n) for label in labels)
        return LinearObserver(A=A, B=B, C=C, D=D, state_names=names)

    def _block(self, M_bar: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C, D)`` of every joint from ``(q', tau)`` to ``d-hat`` at a fixed ``M-bar``."""
        chain = self.chain()
        n = M_bar.shape[0]
        eye = np.eye(n)
        B = np.hstack([np.kron(eye, chain.b_m[:, None]), np.kron(eye, chain.b_u[:, None])])
        B[:, n:] = B[:, n:] @ np.linalg.inv(M_bar)
        C = M_bar @ np.kron(eye, chain.c[None, :])
        D = np.hstack([chain.d_m * M_bar, np.zeros((n, n))])
        return np.kron(eye, chain.A), B, C, D

    # ------------------------------------------------------------------ digital
    def digital_blocks(
        self, loop: LoopData, method: DiscretizationMethod, sample_period: float
    ) -> list[DigitalBlock]:
        """The chains as one block from ``(w_m, tau)`` to ``d_hat`` (the method's ``lti``), and
        ``tau = -kp M-bar q - kd M-bar w_m - d_hat``."""
        Mb = loop.M_bar
        Ad, Bd, Cd, Dd = method.lti(*self._block(Mb), sample_period)
        return [
            DigitalBlock(Ad, Bd, Cd, Dd, ("w_m", "tau"), ("d_hat",)),
            DigitalBlock.static(
                np.hstack([-loop.kp * Mb, -loop.kd * Mb, -np.eye(loop.n)]),
                ("q", "w_m", "d_hat"),
                ("tau",),
            ),
        ]

    def digital_step(self, context: DigitalContext) -> AccelerationStep | None:
        """The chains discretized by the context's method as the exported step
        (:class:`imdob.export.runtime.AccelerationStep`); ``None`` if the rest state is not
        linear in ``q'(0)`` (a chain the step cannot start)."""
        n = context.n
        rest = self.rest_state(np.zeros(n), np.ones(n))
        if not np.array_equal(self.rest_state(np.ones(n), 2 * np.ones(n)), 2 * rest):
            return None
        Ad, Bd, Cd, Dd = context.method.lti(*self.chain().matrices(), context.sample_period)
        return AccelerationStep(
            context.sample_period,
            context.method.name,
            context.kp,
            context.kd,
            np.repeat(Ad[None], n, axis=0),
            np.repeat(Bd[:, 0][None], n, axis=0),
            np.repeat(Bd[:, 1][None], n, axis=0),
            np.repeat(Cd[0][None], n, axis=0),
            np.full(n, Dd[0, 0]),
            np.full(n, Dd[0, 1]),  # != 0 only with tustin
            rest,
            context.torque_limits,
        )

    def digital_law(self, context: DigitalContext) -> Law:
        """Per sample: ``f-hat = Cd x + Dd (q', b)``, ``tau = M-bar (v - f-hat) + N-bar``, ``x+ =
        Ad x + Bd (q', b)`` with ``b = M-bar^-1 (sat(tau) - N-bar)``: the exported step of
        :meth:`digital_step`."""
        step = self.digital_step(context)
        if step is None:
            raise InputError.rule(
                f"observer.{self.table}", "have a rest state linear in q'(0)", self.name
            )
        return step_law(step, context)


def _binomial_chain(r: int, w: float) -> np.ndarray:
    """``w (J - I)``: the ``r x r`` chain ``x_k' = w (x_(k-1) - x_k)`` without its input."""
    return w * (np.eye(r, k=-1) - np.eye(r))


@dataclass(frozen=True)
class ClassicalDOB(AccelerationObserver):
    """The classical DOB with ``Q(s) = (omega_q / (s + omega_q))^r`` (module docstring).

    Parameters
    ----------
    omega_q : float
        Bandwidth of ``Q`` [rad/s], ``> 0``. Default 1000: the pole of every stage at -1000,
        where the proposed observer's ``Q_chi`` has all its poles (roots of ``p_alpha`` at -1,
        ``sigma = 0.001``) and near the geometric mean ``c / sqrt(det M-bar)`` = 958 rad/s of
        the rates of Chen's ``X M-bar^-1`` at ``q*`` (``c = 1000``).
    order : int
        ``r`` in ``1..8``. Default 2: the lowest order for which ``Q P_n^-1 = Q M-bar s^2`` is
        proper, i.e. the position-based DOB of Umeno and Hori (``r = 1`` needs the measured
        rate and is Chen's observer with ``L = omega_q I``); it rolls ``Q`` off at -40 dB/dec.

    Examples
    --------
    >>> dob = ClassicalDOB()
    >>> q, one_minus_q = dob.filter_pair(np.array([0.0, 1000.0j]))
    >>> complex(one_minus_q[0]), complex(np.round(q[1], 12))  # exact 0 at s = 0; Q(j w) = -j/2
    (0j, -0.5j)
    """

    omega_q: float = 1000.0
    order: int = 2

    bandwidth: ClassVar[str] = "omega_q"
    max_order: ClassVar[int] = MAX_ORDER
    name: ClassVar[str] = "dob"
    table: ClassVar[str] = "dob"
    label: ClassVar[str] = "classical DOB (Ohnishi; Umeno & Hori)"
    style: ClassVar[Mapping[str, Any]] = {"color": "#009E73", "ls": "-."}
    help: ClassVar[str] = "computed torque and the classical DOB with a binomial low-pass Q(s)"
    keys: ClassVar[Mapping[str, str]] = {
        "omega_q": "bandwidth of Q(s) = (omega_q / (s + omega_q))^r [rad/s], > 0",
        "order": f"order r of Q(s), an integer in 1..{MAX_ORDER}",
    }

    def filter_pair(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``Q = p^r`` and ``1 - Q = (1 - p) sum_(j<r) p^j``, ``p = w / (s + w)``, ``1 - p = s /
        (s + w)``."""
        s = np.asarray(s, dtype=complex)
        w = self.omega_q
        p = w / (s + w)
        powers = p[None, :] ** np.arange(self.order)[:, None]
        return p**self.order, s / (s + w) * powers.sum(axis=0)

    def chain(self) -> JointChain:
        """``(z_1, x_2, ..., x_r)`` from ``(q', u)``: ``z_1' = -w z_1 - w^2 q' - w u``, ``x_2' =
        w (z_1 + w q') - w x_2``, ...; ``f-hat = x_r``."""
        r, w = self.order, self.omega_q
        b_m = np.zeros(r)
        b_m[0] -= w * w
        if r > 1:
            b_m[1] += w * w
        b_u = np.zeros(r)
        b_u[0] = -w
        c = np.zeros(r)
        c[-1] = 1.0
        labels = ("z1", *(f"x{j}" for j in range(2, r + 1)))
        return JointChain(_binomial_chain(r, w), b_m, b_u, c, w if r == 1 else 0.0, labels)

    def rest_state(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """``z_1(0) = -omega_q q'(0)``, ``x_k(0) = 0``."""
        x = np.zeros((w.size, self.order))
        x[:, 0] = -self.omega_q * w
        return x

    def error_form(self, n: int, kp: float, kd: float) -> ErrorForm:
        """``y_c = (y_1, x_2, ..., x_r)`` per joint, ``y_1 = z_1 + omega_q qd'``:
        ``tau = M-bar (v - x_r) + N-bar`` with ``x_1 = y_1 - omega_q e2``."""
        r, w = self.order, self.omega_q
        k = n * r
        N = 2 * n + k
        eye, zero = np.eye(n), np.zeros((n, n))
        E1 = np.hstack([eye, zero, np.zeros((n, k))])
        E2 = np.hstack([zero, eye, np.zeros((n, k))])
        Y = [np.zeros((n, N)) for _ in range(r)]  # y_c of stage j, every joint
        for j in range(r):
            Y[j][np.arange(n), 2 * n + np.arange(n) * r + j] = 1.0
        X = [Y[0] - w * E2, *Y[1:]]  # x_1, ..., x_r
        rows = [-w * (kp * E1 + kd * E2) + w * w * E2 - w * Y[0] + w * X[-1]]
        rows += [w * (X[j - 1] - X[j]) for j in range(1, r)]
        A = np.zeros((k, N))
        for j, row in enumerate(rows):
            A[j::r] = row
        first = np.zeros((k, n))
        first[::r] = eye
        return ErrorForm(
            T=np.zeros((n, N)),
            P=-X[-1],
            W=None,
            uses_bias=True,
            A=A,
            R=np.zeros((k, 3 * n)),
            G_acc=np.zeros((k, n)),
            G_p=np.zeros((k, n)),
            G_m=np.zeros((k, n)),
            E=np.eye(k),
            F_r=np.zeros((k, n)),
            F_dr=w * first,
            I_q=np.zeros((k, n)),
            I_dq=-w * first,
            blocks=(StateBlock("x", r),),
            state_scale=np.ones(k),
        )
