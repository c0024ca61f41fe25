"""Joint friction of the actual arm and a first-order actuator lag (docs/theory.md has none).

The controller's model is a rigid arm driven by ideal torque sources; the actual arm can have
more. :class:`JointFriction` is a torque ``tau_f(q')`` per joint, opposing the motion::

    tau_f = b q' + f_c tanh(q' / v_s) + (f_s - f_c) exp(-(q' / v_st)^2) tanh(q' / v_s)

(viscous ``b``, Coulomb ``f_c``, optionally Stribeck with static level ``f_s >= f_c`` and
velocity ``v_st``; ``tanh(q' / v_s)`` is the sign function smoothed over ``v_s``).
:class:`FrictionArm` puts it into an arm's bias, ``M q'' + C q' + G + tau_f(q') = tau``, so
every simulator that integrates a :class:`~imdob.plant.base.Manipulator` sees it unchanged.

:class:`ActuatorLag` is a first-order lag from the commanded to the applied torque,
``tau_a' = (tau_cmd - tau_a) / T_a``: it adds ``n`` states, so it is not an arm but a linear
system (:meth:`ActuatorLag.state_space`, :meth:`ActuatorLag.discrete`) in series with one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from imdob.errors import InputError, require_nonnegative, require_positive
from imdob.plant.base import Manipulator

#: Default ``v_s`` [rad/s] of the smoothed sign. Coulomb friction is within 1 % of ``+-f_c`` for
#: ``|q'| > 2.65 v_s``, i.e. above 2.65 mrad/s, a thousandth of a tracking reference's speed;
#: near ``q' = 0`` it acts as a viscous term ``f_c / v_s`` (1000 ``f_c`` N m s/rad), which is
#: what an integrator must resolve: rate ``f_c / (v_s M_ii)``, stiff for explicit methods.
SMOOTHING_VELOCITY = 1e-3
#: Default Stribeck velocity ``v_st`` [rad/s] (the static level decays over ~ 10 mrad/s).
STRIBECK_VELOCITY = 1e-2


def _per_joint(key: str, values: Sequence[float], n: int | None) -> tuple[float, ...]:
    """``values`` as ``n`` floats ``>= 0`` (any number if ``n`` is ``None``), else one
    :class:`InputError` line naming ``key``."""
    if isinstance(values, str) or not isinstance(values, Sequence | np.ndarray):
        raise InputError.rule(key, "be a list of numbers, one per joint", values)
    items = list(values)
    if n is not None and len(items) != n:
        raise InputError.rule(key, f"have one entry per joint ({n})", items)
    return tuple(require_nonnegative(f"{key}[{i}]", v) for i, v in enumerate(items))


@dataclass(frozen=True)
class JointFriction:
    """Viscous, Coulomb and (optionally) Stribeck friction per joint, smoothed at ``q' = 0``.

    Parameters
    ----------
    viscous : sequence of float
        ``b`` per joint [N m s/rad], ``>= 0`` (a URDF's ``<dynamics damping>``).
    coulomb : sequence of float
        ``f_c`` per joint [N m], ``>= 0`` (a URDF's ``<dynamics friction>``).
    stribeck : sequence of float, optional
        Static level ``f_s`` per joint [N m], ``>= f_c``; ``None``: no Stribeck term.
    stribeck_velocity : float
        ``v_st`` [rad/s], ``> 0``.
    smoothing_velocity : float
        ``v_s`` of ``tanh(q' / v_s)`` [rad/s], ``> 0`` (see :data:`SMOOTHING_VELOCITY`).
    key : str
        Names the table in error messages.

    Examples
    --------
    >>> f = JointFriction(viscous=[0.5], coulomb=[2.0])
    >>> f.torque(np.array([1.0])).round(6), f.torque(np.array([0.0]))
    (array([2.5]), array([0.]))
    """

    viscous: tuple[float, ...]
    coulomb: tuple[float, ...]
    stribeck: tuple[float, ...] | None = None
    stribeck_velocity: float = STRIBECK_VELOCITY
    smoothing_velocity: float = SMOOTHING_VELOCITY
    key: str = field(default="plant.actual.friction", compare=False, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "viscous", _per_joint(f"{self.key}.viscous", self.viscous, None))
        n = len(self.viscous)
        set_(self, "coulomb", _per_joint(f"{self.key}.coulomb", self.coulomb, n))
        if self.stribeck is not None:
            fs = _per_joint(f"{self.key}.stribeck", self.stribeck, n)
            for i, (s, c) in enumerate(zip(fs, self.coulomb, strict=True)):
                if s < c:
                    raise InputError.rule(
                        f"{self.key}.stribeck[{i}]", f"be >= coulomb[{i}] ({c:g})", s
                    )
            set_(self, "stribeck", fs)
        for name in ("stribeck_velocity", "smoothing_velocity"):
            set_(self, name, require_positive(f"{self.key}.{name}", getattr(self, name)))

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.viscous)

    def _terms(self, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(tanh(q'/v_s), f_c + (f_s - f_c) e, (f_s - f_c) e)`` with ``e = exp(-(q'/v_st)^2)``."""
        s = np.tanh(dq / self.smoothing_velocity)
        fc = np.asarray(self.coulomb)
        if self.stribeck is None:
            return s, fc, np.zeros_like(fc)
        extra = (np.asarray(self.stribeck) - fc) * np.exp(-((dq / self.stribeck_velocity) ** 2))
        return s, fc + extra, extra

    def torque(self, dq: np.ndarray) -> np.ndarray:
        """``tau_f(q')`` [N m], shape ``(n,)``: the torque the joints lose to friction."""
        dq = np.asarray(dq, dtype=float)
        s, level, _ = self._terms(dq)
        return np.asarray(self.viscous) * dq + level * s

    def jacobian(self, dq: np.ndarray) -> np.ndarray:
        """``d tau_f / d q'``, diagonal ``(n, n)`` [N m s/rad] (analytic).

        ``b + (f_c + (f_s - f_c) e) (1 - tanh^2) / v_s - 2 q' / v_st^2 (f_s - f_c) e tanh``.

        Examples
        --------
        >>> f = JointFriction([0.0], [1.0], smoothing_velocity=0.01)
        >>> float(f.jacobian(np.zeros(1))[0, 0])  # f_c / v_s at rest
        100.0
        """
        dq = np.asarray(dq, dtype=float)
        s, level, extra = self._terms(dq)
        slope = level * (1.0 - s * s) / self.smoothing_velocity
        slope -= 2.0 * dq / self.stribeck_velocity**2 * extra * s
        return np.diag(np.asarray(self.viscous) + slope)

    def to_dict(self) -> dict[str, Any]:
        """Plain dictionary of the coefficients (``stribeck`` ``None`` when absent)."""
        return {
            "viscous": list(self.viscous),
            "coulomb": list(self.coulomb),
            "stribeck": None if self.stribeck is None else list(self.stribeck),
            "stribeck_velocity": self.stribeck_velocity,
            "smoothing_velocity": self.smoothing_velocity,
        }


@dataclass(frozen=True)
class FrictionArm:
    """An arm with joint friction: ``N(q, q') = C(q, q') q' + G(q) + tau_f(q')``.

    Implements :class:`~imdob.plant.base.Manipulator` on ``rigid`` (``M``, ``C``, ``G`` and
    ``d(M a)/dq`` are the rigid arm's; ``bias``, ``acceleration`` and their Jacobians include
    the friction). It has ``acceleration_jacobian`` exactly when ``rigid`` has it; any other
    attribute (``name``, ``total_mass``, ``inertia_q2``, ...) is the rigid arm's.

    Parameters
    ----------
    rigid : Manipulator
        The arm without friction.
    friction : JointFriction
        One entry per joint of ``rigid``.

    Examples
    --------
    >>> from imdob.plant.two_link import LinkParameters, TwoLinkArm
    >>> rigid = TwoLinkArm(LinkParameters(1, 1, 1, 1, 0.1, 0.1, 0.5, 0.5), g=0.0)
    >>> arm = FrictionArm(rigid, JointFriction([0.5, 0.5], [0.0, 0.0]))
    >>> arm.bias(np.zeros(2), np.array([1.0, 0.0])).round(6)
    array([0.5, 0. ])
    """

    rigid: Manipulator
    friction: JointFriction

    def __post_init__(self) -> None:
        if self.friction.n != self.rigid.n:
            raise InputError.rule(
                self.friction.key, f"have one entry per joint ({self.rigid.n})", self.friction.n
            )

    def __getattr__(self, name: str) -> Any:
        # only reached for attributes FrictionArm does not define; dunder lookups (pickle,
        # copy) must not recurse into a half-built instance
        if name.startswith("__") or name == "rigid":
            raise AttributeError(name)
        if name == "acceleration_jacobian":
            getattr(self.rigid, name)  # AttributeError when the rigid arm has none
            return self._acceleration_jacobian
        return getattr(self.rigid, name)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.rigid.n

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The rigid arm's joint names."""
        return self.rigid.joint_names

    @property
    def effort(self) -> np.ndarray | None:
        """The rigid arm's torque limits."""
        return self.rigid.effort

    @property
    def position_limits(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The rigid arm's joint limits."""
        return self.rigid.position_limits

    def inertia(self, q: np.ndarray) -> np.ndarray:
        """``M(q)`` of the rigid arm."""
        return self.rigid.inertia(q)

    def coriolis(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``C(q, q')`` of the rigid arm (friction is not in ``C``, it is in :meth:`bias`)."""
        return self.rigid.coriolis(q, dq)

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """``G(q)`` of the rigid arm."""
        return self.rigid.gravity(q)

    def bias(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``N = C q' + G + tau_f(q')``."""
        return self.rigid.bias(q, dq) + self.friction.torque(dq)

    def acceleration(self, q: np.ndarray, dq: np.ndarray, torque: np.ndarray) -> np.ndarray:
        """``q'' = M^-1 (torque - C q' - G - tau_f(q'))``."""
        tau = np.asarray(torque, dtype=float) - self.friction.torque(dq)
        return self.rigid.acceleration(q, dq, tau)

    def inertia_jacobian(self, q: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``d(M a)/dq`` of the rigid arm."""
        return self.rigid.inertia_jacobian(q, a)

    def bias_jacobian(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(dN/dq, dN/dq' + d tau_f/dq')``."""
        dn_dq, dn_ddq = self.rigid.bias_jacobian(q, dq)
        return dn_dq, dn_ddq + self.friction.jacobian(dq)

    def _acceleration_jacobian(
        self, q: np.ndarray, dq: np.ndarray, torque: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(d q''/dq, d q''/dq', M^-1)`` from the rigid arm's, at ``torque - tau_f``."""
        tau = np.asarray(torque, dtype=float) - self.friction.torque(dq)
        d_dq, d_ddq, M_inv = self.rigid.acceleration_jacobian(q, dq, tau)  # type: ignore[attr-defined]
        return d_dq, d_ddq - M_inv @ self.friction.jacobian(dq), M_inv


def rigid_arm(arm: Manipulator) -> Manipulator:
    """The arm without friction: ``arm.rigid`` of a :class:`FrictionArm`, else ``arm`` itself."""
    return arm.rigid if isinstance(arm, FrictionArm) else arm


@dataclass(frozen=True)
class ActuatorLag:
    """First-order torque lag per joint: ``tau_a' = (tau_cmd - tau_a) / T_a``.

    The applied torque ``tau_a`` is a state (``n`` more per arm): in state-space form
    ``x' = A x + B u`` with ``x = tau_a``, ``u = tau_cmd`` and output ``tau_a = x``.

    Parameters
    ----------
    time_constant : sequence of float
        ``T_a`` per joint [s], ``> 0``.
    key : str
        Names the table in error messages.

    Examples
    --------
    >>> A, B = ActuatorLag([0.01, 0.02]).state_space()
    >>> np.diag(A).tolist(), np.diag(B).tolist()
    ([-100.0, -50.0], [100.0, 50.0])
    """

    time_constant: tuple[float, ...]
    key: str = field(default="plant.actual.actuator", compare=False, repr=False)

    def __post_init__(self) -> None:
        values = list(self.time_constant)
        if not values:
            raise InputError.rule(f"{self.key}.time_constant", "have one entry per joint", values)
        object.__setattr__(
            self,
            "time_constant",
            tuple(
                require_positive(f"{self.key}.time_constant[{i}]", v) for i, v in enumerate(values)
            ),
        )

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.time_constant)

    def state_space(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, B) = (-diag(1/T_a), diag(1/T_a))``, each ``(n, n)``."""
        rate = 1.0 / np.asarray(self.time_constant)
        return np.diag(-rate), np.diag(rate)

    def discrete(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact zero-order-hold form over a period ``h``: ``x[k+1] = A_d x[k] + B_d u[k]``.

        ``A_d = diag(exp(-h/T_a))``, ``B_d = I - A_d`` (``expm`` of the continuous form).
        """
        decay = np.exp(-require_positive("h", h) / np.asarray(self.time_constant))
        return np.diag(decay), np.diag(1.0 - decay)

    def to_dict(self) -> dict[str, Any]:
        """Plain dictionary of the time constants."""
        return {"time_constant": list(self.time_constant)}
