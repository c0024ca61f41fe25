"""The paper's three controllers written equation by equation in the physical variables: the
independent reference of the simulator's tests (``from paper_laws import ...``).

Nothing here comes from the observer plug-ins' error forms: the laws are typed from the paper
(Fig. 1 and eq. (11) for the proposed controller, eq. (4) for computed torque) and from Chen et
al. [11], on any arm given as a :class:`~imdob.plant.base.Manipulator`. Only the per-joint
matrices of the filter ``Q_chi`` are read from :class:`~imdob.observer.filter.InternalModel`
(its own tests check them against the transfer function):

* computed torque: ``tau_r = M-bar (qd'' + kp e1 + kd e2) + N-bar``, ``e1 = qd - q``,
  ``e2 = qd' - q'``;
* proposed, ``x_c = (zeta, x^1, ..., x^n)``: ``zeta' = -(mu/sigma) M-bar^-1 (zeta - q')``,
  ``tau_p-hat = M-bar zeta' + N-bar``, ``x^i' = A x^i + B tau^i``, ``d-hat = tau_p-hat - C x``,
  ``tau = tau_r - d-hat``; ``zeta(0) = q'(0)``, ``x(0) = 0``;
* Chen, ``x_c = z``: ``z' = -L z + L (N-bar - tau - X q')``, ``L = X M-bar^-1``, ``d-hat = z +
  X q'``, ``tau = tau_r - d-hat``; ``z(0) = -X q'(0)``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from imdob.observer.filter import InternalModel
from imdob.plant.base import Manipulator
from imdob.scenario.model import Signal, signals_at


@dataclass(frozen=True)
class PaperLaw:
    """One of the paper's controllers on the nominal arm ``model``.

    ``kind`` is ``"ct"``, ``"proposed"`` (``mu``, ``internal_model``, ``realization``) or
    ``"chen"`` (``X``).
    """

    kind: str
    model: Manipulator
    kp: float
    kd: float
    mu: float = 0.0
    internal_model: InternalModel | None = None
    realization: str = "scaled"
    X: np.ndarray | None = None

    def filter(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C)`` of one joint's ``Q_chi`` in physical time: ``eta`` or ``chi``."""
        im = self.internal_model
        assert im is not None
        if self.realization == "paper":
            return im.paper_matrices()
        F, G, C = im.scaled_matrices()
        return F / im.sigma, G / im.sigma, C

    @property
    def n_states(self) -> int:
        n = self.model.n
        if self.kind == "proposed":
            return n * (1 + self.filter()[0].shape[0])
        return n if self.kind == "chen" else 0

    def initial_state(self, q0: np.ndarray, dq0: np.ndarray) -> np.ndarray:
        n = self.model.n
        if self.kind == "proposed":
            return np.concatenate([dq0, np.zeros(self.n_states - n)])
        if self.kind == "chen":
            return -self.X @ dq0
        return np.zeros(0)

    def reference_torque(self, q, dq, ref) -> np.ndarray:
        qd, dqd, ddqd = ref
        v = ddqd + self.kp * (qd - q) + self.kd * (dqd - dq)
        return self.model.inertia(q) @ v + self.model.bias(q, dq)

    def zeta_rate(self, q, dq, zeta) -> np.ndarray:
        sigma = self.internal_model.sigma  # type: ignore[union-attr]
        return -(self.mu / sigma) * np.linalg.solve(self.model.inertia(q), zeta - dq)

    def torque(self, q, dq, xc, ref) -> np.ndarray:
        """``tau = tau_r - d-hat``."""
        n = self.model.n
        tau_r = self.reference_torque(q, dq, ref)
        if self.kind == "proposed":
            zeta, x = xc[:n], xc[n:].reshape(n, -1)
            tau_p = self.model.inertia(q) @ self.zeta_rate(q, dq, zeta) + self.model.bias(q, dq)
            C = self.filter()[2]
            return tau_r - (tau_p - x @ C[0])
        if self.kind == "chen":
            return tau_r - (xc + self.X @ dq)
        return tau_r

    def state_derivative(self, q, dq, xc, tau) -> np.ndarray:
        n = self.model.n
        if self.kind == "proposed":
            A, B, _ = self.filter()
            x = xc[n:].reshape(n, -1)
            dx = x @ A.T + np.outer(tau, B[:, 0])
            return np.concatenate([self.zeta_rate(q, dq, xc[:n]), dx.ravel()])
        if self.kind == "chen":
            L = self.X @ np.linalg.inv(self.model.inertia(q))
            return -L @ xc + L @ (self.model.bias(q, dq) - tau - self.X @ dq)
        return np.zeros(0)


def paper_rhs(
    plant: Manipulator,
    law: PaperLaw,
    reference: Sequence[Signal],
    disturbance: Sequence[Signal] | None = None,
) -> Callable[[float, np.ndarray], np.ndarray]:
    """``x' = f(t, x)`` for ``x = (q, q', x_c)``: the plant's ``M q'' + N = tau + tau_d``."""
    n = plant.n

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        q, dq, xc = x[:n], x[n : 2 * n], x[2 * n :]
        ref = tuple(signals_at(reference, t, k) for k in range(3))
        tau = law.torque(q, dq, xc, ref)
        tau_d = signals_at(disturbance, t) if disturbance is not None else np.zeros(n)
        ddq = np.linalg.solve(plant.inertia(q), tau + tau_d - plant.bias(q, dq))
        return np.concatenate([dq, ddq, law.state_derivative(q, dq, xc, tau)])

    return rhs


def scenario_law(scenario, kind: str, realization: str = "scaled") -> PaperLaw:
    """The paper law ``kind`` with a scenario's gains, ``mu``, ``Q_chi`` and ``c``."""
    n = scenario.n
    return PaperLaw(
        kind,
        scenario.arm("nominal"),
        scenario.kp,
        scenario.kd,
        mu=scenario.observer("proposed").mu,
        internal_model=scenario.observer("proposed").internal_model,
        realization=realization,
        X=scenario.observer("chen").c * np.tril(np.ones((n, n))),
    )
