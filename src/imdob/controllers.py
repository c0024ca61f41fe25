"""The three controllers of the paper, written equation by equation (any ``n``-DOF arm).

* :class:`ComputedTorque` -- the outer loop, eq. (4), designed on the nominal model ``M-bar``,
  ``N-bar``.
* :class:`InternalModelDOB` -- the proposed controller, Fig. 1 / eq. (11): the filter
  ``zeta' = -(1/sigma) Lambda(q) (zeta - q')``, ``Lambda = mu M-bar^-1``, and per joint the
  internal-model filter ``Q_chi``, in the well-conditioned ``eta`` coordinates by default.
* :class:`ChenNDOB` -- the comparison controller [11]: ``z' = -L z + L (N-bar - tau - p)``,
  ``p = X q'``, ``L = X M-bar^-1``, ``d-hat = z + p``.

Every controller has the same small interface (:class:`Controller`): ``initial_state``,
``torque`` and ``state_derivative``, with the controller state ``x_c`` a flat vector. These are
the readable reference implementations; :mod:`imdob.simulation.closed_loop` compiles the same laws
into
a fused right-hand side for the 2-link arm, and the tests check that both agree.

Reference samples are triples ``(qd, qd', qd'')`` of ``(n,)`` arrays. :data:`CONTROLLERS` names
the runs ``imdob simulate --controller NAME`` offers (``proposed`` is the paper's controller
everywhere in imdob) and :data:`REALIZATIONS` the coordinates of the internal-model filter.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar, Literal, Protocol, runtime_checkable

import numpy as np

from imdob._registry import Registry
from imdob.errors import InputError, require_positive
from imdob.observer.filter import InternalModel
from imdob.plant.base import Manipulator
from imdob.scenario.model import Scenario

Realization = Literal["scaled", "paper"]
#: Coordinates of the internal-model filter states, with the name of those states.
REALIZATIONS: Registry[str] = Registry(
    "realization",
    {"scaled": "eta", "paper": "chi"},
    {
        "scaled": "eta, the proof's well-conditioned coordinates",
        "paper": "chi of realization (11), entries up to sigma^-nu; for cross-checks",
    },
)

Reference = tuple[np.ndarray, np.ndarray, np.ndarray]


@runtime_checkable
class Controller(Protocol):
    """What the simulator needs from a controller with state ``x_c``."""

    name: ClassVar[str]

    @property
    def n_states(self) -> int:
        """Length of the controller state ``x_c``."""
        ...

    def state_names(self) -> tuple[str, ...]:
        """A name per entry of ``x_c``."""
        ...

    def initial_state(self, q0: np.ndarray, dq0: np.ndarray) -> np.ndarray:
        """``x_c(0)`` for the plant starting at ``(q0, dq0)``."""
        ...

    def torque(self, q: np.ndarray, dq: np.ndarray, xc: np.ndarray, ref: Reference) -> np.ndarray:
        """Joint torque ``tau`` applied to the plant."""
        ...

    def state_derivative(
        self, q: np.ndarray, dq: np.ndarray, xc: np.ndarray, tau: np.ndarray
    ) -> np.ndarray:
        """``x_c'`` given the torque ``tau`` that :meth:`torque` returned."""
        ...


@dataclass(frozen=True)
class ComputedTorque:
    """Computed torque on the nominal model, eq. (4).

    ``tau_r = M-bar(q) (qd'' + Kp e1 + Kd e2) + N-bar(q, q')`` with ``e1 = qd - q``,
    ``e2 = qd' - q'``, ``Kp = kp I``, ``Kd = kd I``. On the nominal plant the error obeys
    ``e' = Ae e`` with ``Ae = [[0, I], [-Kp, -Kd]]``, Hurwitz iff ``kp > 0`` and ``kd > 0``.

    Parameters
    ----------
    model : Manipulator
        The nominal arm (``M-bar``, ``N-bar``).
    kp, kd : float
        Proportional and derivative gains, both ``> 0``.

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> ct = ComputedTorque.from_scenario(load_scenario())
    >>> bool(np.all(np.linalg.eigvals(ct.error_matrix()).real < 0))
    True
    """

    model: Manipulator
    kp: float
    kd: float
    name: ClassVar[str] = "ct"

    def __post_init__(self) -> None:
        if not (self.kp > 0 and self.kd > 0):
            raise InputError(
                "kp, kd must make Ae = [[0, I], [-kp I, -kd I]] Hurwitz (kp > 0 and kd > 0), "
                f"got kp = {self.kp!r}, kd = {self.kd!r}"
            )

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> ComputedTorque:
        """The outer loop of a scenario on its nominal arm."""
        return cls(scenario.arm("nominal"), scenario.kp, scenario.kd)

    def error_matrix(self) -> np.ndarray:
        """``Ae = [[0, I], [-Kp, -Kd]]`` of the nominal error dynamics ``e' = Ae e``."""
        n = self.model.n
        eye, zero = np.eye(n), np.zeros((n, n))
        return np.block([[zero, eye], [-self.kp * eye, -self.kd * eye]])

    def nominal_error(self, t: np.ndarray, e0: np.ndarray) -> np.ndarray:
        """``e(t) = exp(Ae t) e(0)``: the exact error of this law on its own model, ``(2n, K)``.

        The ``nominal`` run (computed torque on the nominal plant, no disturbance) must follow
        it; the tests and the benchmark use it to check the ``q-bar`` run.
        """
        from scipy.linalg import expm

        t = np.asarray(t, dtype=float)
        return (expm(self.error_matrix() * t[:, None, None]) @ np.asarray(e0, float)).T

    def outer_acceleration(self, q: np.ndarray, dq: np.ndarray, ref: Reference) -> np.ndarray:
        """``v = qd'' + Kp e1 + Kd e2``, the acceleration the outer loop asks for."""
        qd, dqd, ddqd = ref
        return ddqd + self.kp * (qd - q) + self.kd * (dqd - dq)

    def reference_torque(self, q: np.ndarray, dq: np.ndarray, ref: Reference) -> np.ndarray:
        """``tau_r = M-bar(q) v + N-bar(q, q')``, eq. (4)."""
        v = self.outer_acceleration(q, dq, ref)
        return self.model.inertia(q) @ v + self.model.bias(q, dq)

    # Controller interface: computed torque alone has no state.
    @property
    def n_states(self) -> int:
        """0: computed torque is static."""
        return 0

    def state_names(self) -> tuple[str, ...]:
        """No state."""
        return ()

    def initial_state(self, q0: np.ndarray, dq0: np.ndarray) -> np.ndarray:
        """Empty state."""
        return np.zeros(0)

    def torque(self, q: np.ndarray, dq: np.ndarray, xc: np.ndarray, ref: Reference) -> np.ndarray:
        """``tau = tau_r``."""
        return self.reference_torque(q, dq, ref)

    def state_derivative(
        self, q: np.ndarray, dq: np.ndarray, xc: np.ndarray, tau: np.ndarray
    ) -> np.ndarray:
        """Empty derivative."""
        return np.zeros(0)


@dataclass(frozen=True)
class InternalModelDOB:
    """The proposed controller: disturbance observer with the internal model (Fig. 1, eq. (11)).

    State ``x_c = (zeta, x^1, ..., x^n)`` (joint-major, the ``I_n ⊗`` ordering), where ``x^i``
    is the filter state of joint ``i``: ``eta^i`` (``realization="scaled"``, default) or the
    paper's ``chi^i`` (``"paper"``; entries up to ``sigma^-nu``, for cross-checks only).

    * ``zeta' = -(1/sigma) Lambda(q) (zeta - q')``, ``Lambda(q) = mu M-bar(q)^-1``;
    * ``tau_p-hat = M-bar zeta' + N-bar = -(mu/sigma) (zeta - q') + N-bar`` (no inverse needed);
    * ``sigma eta^i' = (A_nu - alpha^fl C_nu) eta^i + (alpha^fl - Delta_sigma delta^fl) tau^i``
      or ``chi^i' = (A_nu - Delta_sigma^-1 alpha^fl C_nu) chi^i + (Delta_sigma^-1 alpha^fl -
      delta^fl) tau^i`` -- the same ``Q_chi`` (``chi = sigma Delta_sigma^-1 eta``);
    * ``d-hat = tau_p-hat - (I_n ⊗ C_nu) x``, ``tau = tau_r - d-hat``.

    Initial state: ``zeta(0) = q'(0)`` (the filter starts at rest), ``x(0) = 0``.

    Parameters
    ----------
    outer : ComputedTorque
        The outer loop (4) on the nominal model.
    internal_model : InternalModel
        ``Q_chi``: frequency set, ``alpha``, ``sigma``.
    mu : float
        Gain of ``Lambda = mu M-bar^-1``, ``> 0``.
    realization : {"scaled", "paper"}
        Coordinates of the filter states.

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> dob = InternalModelDOB.from_scenario(load_scenario())
    >>> dob.n_states, dob.state_names()[:3]
    (16, ('zeta[0]', 'zeta[1]', 'eta[0][0]'))
    """

    outer: ComputedTorque
    internal_model: InternalModel
    mu: float
    realization: Realization = "scaled"
    name: ClassVar[str] = "proposed"

    def __post_init__(self) -> None:
        require_positive("mu", self.mu)
        REALIZATIONS.check(self.realization)

    @classmethod
    def from_scenario(
        cls, scenario: Scenario, *, realization: Realization = "scaled"
    ) -> InternalModelDOB:
        """The proposed controller with a scenario's ``mu``, ``sigma`` and ``alpha``."""
        return cls(
            ComputedTorque.from_scenario(scenario),
            scenario.internal_model,
            scenario.mu,
            realization,
        )

    @property
    def sigma(self) -> float:
        """Time-scale parameter of the observer."""
        return self.internal_model.sigma

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.outer.model.n

    @property
    def filter_state_name(self) -> str:
        """``"eta"`` or ``"chi"``."""
        return REALIZATIONS[self.realization]

    def filter_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-joint ``(A, B, C)`` with ``x' = A x + B tau``, ``Q_chi tau = C x``.

        ``(F / sigma, G / sigma, C_nu)`` from :meth:`InternalModel.scaled_matrices`, or
        realization (11) itself from :meth:`InternalModel.paper_matrices`.
        """
        if self.realization == "paper":
            return self.internal_model.paper_matrices()
        F, G, C = self.internal_model.scaled_matrices()
        return F / self.sigma, G / self.sigma, C

    def filter_state_scale(self) -> np.ndarray:
        """Per-joint factor from ``eta`` to these coordinates: 1, or ``sigma Delta_sigma^-1``.

        ``chi_k = sigma^(1-k) eta_k`` (``k = 1..nu``); the simulator scales tolerances with it so
        both realizations are integrated to the same accuracy.
        """
        if self.realization == "paper":
            return self.sigma ** (1.0 - np.arange(1.0, self.internal_model.nu + 1))
        return np.ones(self.internal_model.nu)

    @property
    def n_states(self) -> int:
        """``n (1 + nu)``."""
        return self.n * (1 + self.internal_model.nu)

    def state_names(self) -> tuple[str, ...]:
        """``zeta[i]`` then ``eta[i][k]`` (or ``chi[i][k]``)."""
        nu, label = self.internal_model.nu, self.filter_state_name
        return tuple(f"zeta[{i}]" for i in range(self.n)) + tuple(
            f"{label}[{i}][{k}]" for i in range(self.n) for k in range(nu)
        )

    def split(self, xc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(zeta, x)`` with ``x`` of shape ``(n, nu)``."""
        return xc[: self.n], xc[self.n :].reshape(self.n, self.internal_model.nu)

    def initial_state(self, q0: np.ndarray, dq0: np.ndarray) -> np.ndarray:
        """``zeta(0) = q'(0)``, filter states zero."""
        return np.concatenate([np.asarray(dq0, dtype=float), np.zeros(self.n_states - self.n)])

    def zeta_rate(self, q: np.ndarray, dq: np.ndarray, zeta: np.ndarray) -> np.ndarray:
        """``zeta' = -(1/sigma) Lambda(q) (zeta - q') = -(mu/sigma) M-bar^-1 (zeta - q')``."""
        return -(self.mu / self.sigma) * np.linalg.solve(self.outer.model.inertia(q), zeta - dq)

    def estimated_plant_torque(self, q: np.ndarray, dq: np.ndarray, zeta: np.ndarray) -> np.ndarray:
        """``tau_p-hat = M-bar zeta' + N-bar = -(mu/sigma) (zeta - q') + N-bar``."""
        return -(self.mu / self.sigma) * (zeta - dq) + self.outer.model.bias(q, dq)

    def disturbance_estimate(self, q: np.ndarray, dq: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """``d-hat = tau_p-hat - (I_n ⊗ C_nu) x``."""
        zeta, x = self.split(xc)
        _, _, C = self.filter_matrices()
        return self.estimated_plant_torque(q, dq, zeta) - x @ C[0]

    def torque(self, q: np.ndarray, dq: np.ndarray, xc: np.ndarray, ref: Reference) -> np.ndarray:
        """``tau = tau_r - d-hat``."""
        return self.outer.reference_torque(q, dq, ref) - self.disturbance_estimate(q, dq, xc)

    def state_derivative(
        self, q: np.ndarray, dq: np.ndarray, xc: np.ndarray, tau: np.ndarray
    ) -> np.ndarray:
        """``(zeta', x')`` with ``x^i' = A x^i + B tau^i`` per joint."""
        zeta, x = self.split(xc)
        A, B, _ = self.filter_matrices()
        dx = x @ A.T + np.outer(tau, B[:, 0])
        return np.concatenate([self.zeta_rate(q, dq, zeta), dx.ravel()])


def chen_gain(c: float, n: int = 2) -> np.ndarray:
    """Chen's observer gain ``X = c * (lower-triangular matrix of ones)``; ``c [[1, 0], [1, 1]]``.

    For the 2-link arm this is the design of [11]; for other ``n`` it is a choice of imdob.
    """
    require_positive("chen_c", c)
    return c * np.tril(np.ones((n, n)))


@dataclass(frozen=True)
class ChenNDOB:
    """Chen et al.'s nonlinear disturbance observer [11] with computed torque.

    ``z' = -L(q) z + L(q) (N-bar(q, q') - tau - p(q'))``, ``d-hat = z + p(q')``,
    ``p = X q'``, ``L = X M-bar(q)^-1``, ``tau = tau_r - d-hat``; so
    ``d-hat' = L (d - d-hat)`` for the lumped disturbance ``d = M-bar q'' + N-bar - tau``.

    Initial state: ``z(0) = -X q'(0)`` so that ``d-hat(0) = 0`` (the observer knows nothing at
    start, like ``chi(0) = 0`` of the proposed controller; ``z(0) = 0`` for an arm at rest).

    Parameters
    ----------
    outer : ComputedTorque
        The outer loop (4).
    gain : ndarray
        ``X``, ``(n, n)``; :func:`chen_gain` gives ``c [[1, 0], [1, 1]]``.

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> ChenNDOB.from_scenario(load_scenario()).gain
    array([[1000.,    0.],
           [1000., 1000.]])
    """

    outer: ComputedTorque
    gain: np.ndarray
    name: ClassVar[str] = "chen"

    def __post_init__(self) -> None:
        n = self.outer.model.n
        if np.shape(self.gain) != (n, n) or not np.all(np.isfinite(self.gain)):
            raise InputError.rule("gain", f"be a finite {n}x{n} matrix", np.shape(self.gain))

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> ChenNDOB:
        """Chen's observer with ``c = scenario.chen_c``."""
        return cls(ComputedTorque.from_scenario(scenario), chen_gain(scenario.chen_c, scenario.n))

    @property
    def n_states(self) -> int:
        """``n``."""
        return self.outer.model.n

    def state_names(self) -> tuple[str, ...]:
        """``z[i]``."""
        return tuple(f"z[{i}]" for i in range(self.n_states))

    def initial_state(self, q0: np.ndarray, dq0: np.ndarray) -> np.ndarray:
        """``z(0) = -X q'(0)``: ``d-hat(0) = 0``."""
        return -self.gain @ np.asarray(dq0, dtype=float)

    def disturbance_estimate(self, dq: np.ndarray, z: np.ndarray) -> np.ndarray:
        """``d-hat = z + X q'``."""
        return z + self.gain @ dq

    def torque(self, q: np.ndarray, dq: np.ndarray, xc: np.ndarray, ref: Reference) -> np.ndarray:
        """``tau = tau_r - d-hat``."""
        return self.outer.reference_torque(q, dq, ref) - self.disturbance_estimate(dq, xc)

    def state_derivative(
        self, q: np.ndarray, dq: np.ndarray, xc: np.ndarray, tau: np.ndarray
    ) -> np.ndarray:
        """``z' = -L z + L (N-bar - tau - X q')``, ``L = X M-bar^-1``."""
        model = self.outer.model
        L = self.gain @ np.linalg.inv(model.inertia(q))
        return -L @ xc + L @ (model.bias(q, dq) - tau - self.gain @ dq)


AnyController = ComputedTorque | InternalModelDOB | ChenNDOB


@dataclass(frozen=True)
class ControllerChoice:
    """A ``--controller`` choice: how its law is built, the arm it drives, whether ``tau_d`` acts.

    Attributes
    ----------
    build : callable
        ``build(scenario, realization)`` returns the controller.
    arm : {"nominal", "actual"}
        The arm the torque acts on (:meth:`Scenario.arm`).
    disturbed : bool
        Whether the scenario's disturbance ``tau_d`` is applied.
    """

    build: Callable[[Scenario, Realization], AnyController]
    arm: Literal["nominal", "actual"]
    disturbed: bool


#: The runs of ``imdob simulate``: ``nominal`` and ``ct`` share computed torque, on two arms.
CONTROLLERS: Registry[ControllerChoice] = Registry(
    "controller",
    {
        "nominal": ControllerChoice(lambda s, r: ComputedTorque.from_scenario(s), "nominal", False),
        "ct": ControllerChoice(lambda s, r: ComputedTorque.from_scenario(s), "actual", True),
        "proposed": ControllerChoice(
            lambda s, r: InternalModelDOB.from_scenario(s, realization=r), "actual", True
        ),
        "chen": ControllerChoice(lambda s, r: ChenNDOB.from_scenario(s), "actual", True),
    },
    {
        "nominal": "computed torque on the nominal arm without disturbance: the paper's q-bar",
        "ct": "computed torque alone on the actual, disturbed arm",
        "proposed": "the paper's controller: computed torque and the internal-model observer",
        "chen": "computed torque and Chen's observer [11]",
    },
)


def build_controller(
    scenario: Scenario, kind: str, *, realization: Realization = "scaled"
) -> AnyController:
    """The controller for ``imdob simulate --controller KIND`` (``nominal`` and ``ct`` share one).

    Parameters
    ----------
    scenario : Scenario
        Gains, ``sigma``, ``alpha`` and the nominal arm.
    kind : str
        A name of :data:`CONTROLLERS`.
    realization : {"scaled", "paper"}
        Coordinates of the proposed controller's filter (:data:`REALIZATIONS`).

    Returns
    -------
    ComputedTorque or InternalModelDOB or ChenNDOB

    Raises
    ------
    InputError
        ``kind`` is not a name of :data:`CONTROLLERS`.

    Examples
    --------
    >>> from imdob.scenario.model import load_scenario
    >>> build_controller(load_scenario(), "chen").name
    'chen'
    """
    return CONTROLLERS.choose(kind).build(scenario, realization)
