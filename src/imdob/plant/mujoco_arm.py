"""MuJoCo as the actual arm: the same URDF, stepped by a physics engine imdob did not write.

:class:`MujocoArm` loads a URDF into MuJoCo (extra ``physics``: ``pip install "imdob[physics]"``)
and steps it under a torque held over each step (a zero-order hold, as the digital controller
applies it). The URDF is edited first, as text, so that MuJoCo reads the arm imdob's
:class:`~imdob.plant.urdf.UrdfArm` reads:

* payloads and mass scales are applied by :func:`~imdob.plant.urdf.edited_urdf` (the same
  edit Pinocchio gets); rotor inertias become MuJoCo's ``dof_armature``;
* ``<visual>`` and ``<collision>`` elements are removed, so no mesh file is ever opened and
  nothing collides, and so is a ``<mujoco>`` element (its compiler options, such as
  ``balanceinertia``, would change the arm Pinocchio reads);
* a locked joint becomes a fixed one, its position folded into the joint's origin (Pinocchio's
  ``buildReducedModel`` does the same);
* joint limits are switched off (imdob's rigid-body model has none; the scenario checks that
  the reference stays inside them);
* joint friction is :class:`~imdob.plant.friction.JointFriction`'s, mapped to MuJoCo's own
  ``damping`` (viscous ``b``) and ``frictionloss`` (Coulomb ``f_c``, a constraint MuJoCo's
  solver resolves: no ``tanh`` smoothing, hence no ``smoothing_velocity``); MuJoCo has no
  Stribeck term, so one is refused. Without friction both are zero, whatever the URDF says.

The integrator is MuJoCo's ``implicitfast`` by default (semi-implicit Euler, implicit in the
joint damping; first order, one dynamics evaluation per step) or ``RK4`` (the classical
4-stage method; measured on the Panda, 10 steps per 1 ms period: 88 us for ``implicitfast``,
277 us for ``RK4``, so 10 s at 1 kHz take 0.9 s or 2.8 s). The time step is fixed when the arm
is built, and :meth:`MujocoArm.step` over a control period takes at least
:data:`MIN_SUBSTEPS` of them. Gravity is the scenario's vector in the URDF's base frame.

MuJoCo is imported only when an arm is built (:func:`mujoco_module`), so ``import imdob`` and
every other plant do not need it.
"""

from __future__ import annotations

import math
import threading
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from imdob.errors import InputError, require_finite, require_positive
from imdob.plant.friction import JointFriction
from imdob.plant.robots import robot_urdf
from imdob.plant.urdf import DEFAULT_GRAVITY, ArmChanges, edited_urdf

if TYPE_CHECKING:
    import mujoco

#: MuJoCo integrators an arm may use (``mjtIntegrator`` names without ``mjINT_``).
INTEGRATORS: tuple[str, ...] = ("implicitfast", "RK4")
#: Fewest MuJoCo steps per :meth:`MujocoArm.step` (the time step is at most a tenth of it).
MIN_SUBSTEPS = 10
#: Relative tolerance on ``dt`` being a whole number of time steps.
_STEP_TOLERANCE = 1e-9
#: Child elements of a joint that a fixed joint must not keep.
_MOVING_JOINT_TAGS = ("axis", "limit", "dynamics", "mimic", "calibration", "safety_controller")


def mujoco_module() -> Any:
    """The ``mujoco`` package, or one :class:`InputError` line naming the extra to install."""
    try:
        import mujoco
    except ImportError:
        raise InputError.rule(
            "plant.actual.engine", 'have MuJoCo installed (pip install "imdob[physics]")', "mujoco"
        ) from None
    return mujoco


def _rotation(rpy: Sequence[float]) -> np.ndarray:
    """URDF ``rpy`` (fixed axes x, y, z) as a rotation matrix ``Rz(y) Ry(p) Rx(r)``."""
    (cr, cp, cy), (sr, sp, sy) = np.cos(rpy), np.sin(rpy)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    """The URDF ``rpy`` of a rotation matrix (inverse of :func:`_rotation`)."""
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    return (math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0]))


def _numbers(element: ET.Element | None, name: str, default: str) -> np.ndarray:
    text = default if element is None else element.get(name, default)
    return np.array([require_finite(f"URDF attribute {name!r}", v) for v in text.split()])


def _lock(joint: ET.Element, value: float) -> None:
    """Make a revolute or prismatic ``joint`` fixed at ``value``, folded into its origin."""
    origin = joint.find("origin")
    if origin is None:
        origin = ET.SubElement(joint, "origin")
    xyz, rpy = _numbers(origin, "xyz", "0 0 0"), _numbers(origin, "rpy", "0 0 0")
    axis = _numbers(joint.find("axis"), "xyz", "1 0 0")
    axis = axis / np.linalg.norm(axis)
    R = _rotation(rpy)
    if joint.get("type") == "prismatic":
        xyz = xyz + R @ (value * axis)
    else:  # revolute: R times the rotation by value about axis (Rodrigues)
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        R = R @ (np.eye(3) + math.sin(value) * K + (1 - math.cos(value)) * K @ K)
    origin.set("xyz", " ".join(repr(float(v)) for v in xyz))
    origin.set("rpy", " ".join(repr(v) for v in _rpy(R)))
    joint.set("type", "fixed")
    for tag in _MOVING_JOINT_TAGS:
        for child in joint.findall(tag):
            joint.remove(child)


def mujoco_urdf(
    root: ET.Element, locked: Mapping[str, float] | None = None, key: str = "plant.urdf"
) -> str:
    """URDF text for MuJoCo: no geometry, locked joints fixed, no ``<mujoco>`` element.

    Parameters
    ----------
    root : xml.etree.ElementTree.Element
        The URDF (:func:`~imdob.plant.urdf.edited_urdf`); not changed.
    locked : mapping of str to float, optional
        ``{joint: position}`` of joints held fixed.
    key : str
        Names the input in error messages.

    Returns
    -------
    str
    """
    root = ET.fromstring(ET.tostring(root))
    for parent in root.iter():
        for child in [c for c in parent if c.tag in ("visual", "collision", "mujoco")]:
            parent.remove(child)
    joints = {j.get("name"): j for j in root.findall("joint")}
    for name, value in (locked or {}).items():
        joint = joints.get(name)
        if joint is None or joint.get("type") not in ("revolute", "prismatic"):
            rule = "be a revolute or prismatic joint of the URDF"
            raise InputError.rule(f"{key} locked joint", rule, name)
        _lock(joint, require_finite(f"{key} locked joint {name!r}", value))
    return ET.tostring(root, encoding="unicode")


class _PerThreadData(threading.local):
    """One MuJoCo ``MjData`` per thread."""

    def __init__(self, mj: Any, model: mujoco.MjModel) -> None:
        self.data = mj.MjData(model)


class MujocoArm:
    """A serial arm stepped by MuJoCo: ``M(q)``, ``N(q, q')`` and ``step``.

    Build it with :meth:`from_urdf` (URDF text, edited as the module says) or
    :meth:`from_robot` (a built-in robot or a URDF file). The MuJoCo model does not change
    after construction; each thread steps its own ``MjData``; every array returned is the
    caller's own.

    Parameters
    ----------
    urdf : str
        URDF text MuJoCo reads as it is (:func:`mujoco_urdf`).
    gravity : sequence of 3 float
        In the base frame [m/s^2].
    friction : JointFriction, optional
        Viscous and Coulomb friction per joint (no Stribeck); ``None``: none.
    armature : sequence of float, optional
        Rotor inertia per joint [kg m^2]; ``None``: zero.
    integrator : {"implicitfast", "RK4"}
        MuJoCo's integrator (see the module).
    timestep : float
        MuJoCo's time step [s]; :meth:`step` periods are whole multiples of at least
        :data:`MIN_SUBSTEPS` of it.
    name : str
        For messages and reports.
    key : str
        Names the input in error messages.

    Raises
    ------
    InputError
        A URDF MuJoCo cannot read (its first line as the reason), a joint that is not one
        degree of freedom, friction with a Stribeck term or of the wrong length, a bad
        integrator or time step; MuJoCo not installed.
    """

    def __init__(
        self,
        urdf: str,
        *,
        gravity: Sequence[float] = DEFAULT_GRAVITY,
        friction: JointFriction | None = None,
        armature: Sequence[float] | None = None,
        integrator: str = "implicitfast",
        timestep: float = 1e-4,
        name: str = "urdf",
        key: str = "plant.actual",
    ) -> None:
        mj = mujoco_module()
        self._mj = mj
        if len(gravity) != 3:
            raise InputError.rule("plant.gravity", "be a list of 3 numbers", gravity)
        self._args: dict[str, Any] = {
            "gravity": tuple(
                require_finite(f"plant.gravity[{i}]", g) for i, g in enumerate(gravity)
            ),
            "friction": friction,
            "armature": None if armature is None else tuple(armature),
            "integrator": integrator,
            "timestep": require_positive(f"{key}.timestep", timestep),
            "name": str(name),
            "key": key,
        }
        self._urdf = urdf
        if integrator not in INTEGRATORS:
            raise InputError.rule(f"{key}.integrator", f"be one of {INTEGRATORS}", integrator)
        try:
            model = mj.MjModel.from_xml_string(urdf)
        except ValueError as exc:
            reason = str(exc).strip().splitlines()[0] if str(exc).strip() else "no reason"
            raise InputError.rule(key, f"be a URDF MuJoCo can read ({reason})", name) from None
        if model.nq != model.nv or model.nv != model.njnt or model.nv == 0:
            raise InputError.rule(
                key, "have revolute or prismatic joints only (one coordinate each)", name
            )
        n = model.nv
        model.opt.gravity[:] = self._args["gravity"]
        model.opt.timestep = self._args["timestep"]
        model.opt.integrator = getattr(mj.mjtIntegrator, f"mjINT_{integrator.upper()}")
        model.jnt_limited[:] = 0
        model.dof_damping[:] = 0.0
        model.dof_frictionloss[:] = 0.0
        if friction is not None:
            if friction.n != n:
                raise InputError.rule(friction.key, f"have one entry per joint ({n})", friction.n)
            if friction.stribeck is not None:
                raise InputError.rule(
                    f"{friction.key}.stribeck", "be left out for MuJoCo (it has none)", "given"
                )
            model.dof_damping[:] = friction.viscous
            model.dof_frictionloss[:] = friction.coulomb
        model.dof_armature[:] = 0.0 if armature is None else _per_joint(armature, n, key)
        self._model = model
        self._local = _PerThreadData(mj, model)
        self._names = tuple(model.joint(i).name for i in range(n))

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(
        cls,
        text: str,
        *,
        changes: ArmChanges | None = None,
        locked: Mapping[str, float] | None = None,
        key: str = "plant.actual",
        source: str = "<URDF text>",
        **options: Any,
    ) -> MujocoArm:
        """An arm from URDF text, edited for MuJoCo (see the module).

        Parameters
        ----------
        text : str
            The URDF.
        changes : ArmChanges, optional
            Payloads, mass scales and rotor inertias.
        locked : mapping of str to float, optional
            ``{joint: position}`` of joints held fixed.
        key, source : str
            Name the input and the file in error messages.
        **options
            ``gravity``, ``friction``, ``integrator``, ``timestep``, ``name``: see the class.

        Returns
        -------
        MujocoArm
        """
        root = edited_urdf(text, changes, key=key, source=source)
        options.setdefault("name", root.get("name", "urdf"))
        if changes is not None and changes.armature is not None:
            options["armature"] = changes.armature
        return cls(mujoco_urdf(root, locked, key), key=key, **options)

    @classmethod
    def from_robot(cls, source: str, *, key: str = "plant.robot", **options: Any) -> MujocoArm:
        """A built-in robot (its locked joints too) or a URDF file; ``options`` as for
        :meth:`from_urdf`."""
        text, path, locked = robot_urdf(source, key)
        return cls.from_urdf(text, locked=locked, key=key, source=path, **options)

    # ------------------------------------------------------------------ description
    def __repr__(self) -> str:
        return f"MujocoArm({self.name!r}, n={self.n}, {self.integrator}, dt={self.timestep:g})"

    def __getstate__(self) -> dict[str, Any]:
        return {"urdf": self._urdf, **self._args}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state)  # type: ignore[misc]

    @property
    def name(self) -> str:
        """The arm's name (the URDF's robot name unless given)."""
        return self._args["name"]

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self._model.nv)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """MuJoCo's joint names, in ``q`` order (the URDF's tree order, as Pinocchio's)."""
        return self._names

    @property
    def integrator(self) -> str:
        """MuJoCo's integrator (one of :data:`INTEGRATORS`)."""
        return self._args["integrator"]

    @property
    def timestep(self) -> float:
        """MuJoCo's time step [s]."""
        return self._args["timestep"]

    @property
    def description(self) -> str:
        """One line for outputs: engine, version, integrator and time step."""
        return (
            f"MuJoCo {self._mj.__version__}, integrator {self.integrator}, "
            f"time step {self.timestep:g} s"
        )

    # ------------------------------------------------------------------ dynamics
    def _set_state(self, q: np.ndarray, dq: np.ndarray) -> Any:
        data = self._local.data
        data.qpos[:] = q
        data.qvel[:] = dq
        return data

    def inertia(self, q: np.ndarray) -> np.ndarray:
        """``M(q)`` by ``mj_fullM`` (armature included), ``(n, n)``."""
        mj, data = self._mj, self._set_state(q, np.zeros(self.n))
        mj.mj_fwdPosition(self._model, data)
        M = np.zeros((self.n, self.n))
        mj.mj_fullM(self._model, data, M)
        return M

    def bias(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``N(q, q') = C q' + G``: MuJoCo's ``qfrc_bias`` (joint damping and friction loss are
        not in it: MuJoCo applies them as passive and constraint forces)."""
        mj, data = self._mj, self._set_state(q, dq)
        mj.mj_fwdPosition(self._model, data)
        mj.mj_fwdVelocity(self._model, data)
        return data.qfrc_bias.copy()

    def step(
        self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The state after ``dt`` under joint torques held over each MuJoCo step.

        Parameters
        ----------
        q, dq : ndarray
            Angles and rates at the start, ``(n,)``.
        tau : ndarray
            Joint torques (``qfrc_applied``): ``(n,)`` held over ``dt`` (a zero-order hold), or
            ``(k, n)`` with one row per MuJoCo step (``k = dt / timestep``), for torques that
            change within ``dt`` (a disturbance, an actuator's response).
        dt : float
            A whole number ``k``, at least :data:`MIN_SUBSTEPS`, of :attr:`timestep` [s].

        Returns
        -------
        tuple of ndarray
            ``(q, dq)`` at ``dt``.
        """
        steps = round(dt / self.timestep)
        if steps < MIN_SUBSTEPS or abs(steps * self.timestep - dt) > _STEP_TOLERANCE * dt:
            raise InputError.rule(
                "dt",
                f"be a whole number >= {MIN_SUBSTEPS} of MuJoCo time steps ({self.timestep:g} s)",
                dt,
            )
        tau = np.asarray(tau, dtype=float)
        if tau.shape not in ((self.n,), (steps, self.n)):
            rule = f"have shape ({self.n},) or ({steps}, {self.n}) (one row per MuJoCo step)"
            raise InputError.rule("tau", rule, f"shape {tau.shape}")
        data = self._set_state(q, dq)
        if tau.ndim == 1:
            data.qfrc_applied[:] = tau
            self._mj.mj_step(self._model, data, steps)
        else:
            for row in tau:
                data.qfrc_applied[:] = row
                self._mj.mj_step(self._model, data)
        return data.qpos.copy(), data.qvel.copy()


def _per_joint(values: Sequence[float], n: int, key: str) -> np.ndarray:
    items = list(values)
    if len(items) != n:
        raise InputError.rule(f"{key}.armature", f"have one entry per joint ({n})", items)
    return np.array([require_finite(f"{key}.armature[{i}]", v) for i, v in enumerate(items)])
