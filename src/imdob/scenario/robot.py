"""URDF arms in a scenario: the ``[plant]`` keys of a robot, and a template per robot.

A scenario whose ``[plant]`` table has ``robot`` (a built-in name, see
:data:`~imdob.plant.robots.ROBOTS`, or the path of a URDF file, relative to the scenario file)
describes any serial arm with Pinocchio's rigid-body dynamics instead of the paper's 2-link
arm. Its keys (``imdob scenario --robot panda`` prints them with their defaults)::

    [plant]
    robot = "panda"                    # or "arms/mine.urdf"
    gravity = [0.0, 0.0, -9.81]        # in the URDF's base frame [m/s^2]

    [plant.actual]                     # how the actual arm differs from the model (optional)
    urdf = "measured.urdf"             # a second URDF with the same joints, or:
    armature = [0.1, ...]              # rotor inertia per joint [kg m^2], added to M
    mass_scale = { panda_link3 = 1.1 } # link mass and inertia times k
    [[plant.actual.payload]]           # a body fixed to a link (default: the flange)
    mass = 1.0
    com = [0.0, 0.0, 0.05]             # in the link's frame [m]
    inertia = [1e-3, 0, 0, 1e-3, 0, 1e-3]   # ixx ixy ixz iyy iyz izz about the com
    mass_range = [0.0, 2.0]            # masses the robustness check covers (optional)

``[plant.actual]`` also takes ``engine``, ``[plant.actual.friction]`` and
``[plant.actual.actuator]`` (:mod:`imdob.scenario.actual`); the friction defaults to the actual
URDF's ``<dynamics damping friction>``.

``mass_range`` makes the payload's mass an axis of the ``A_psi`` scan (``imdob lmi``, the
report's section 4): the payload keeps its centre of mass and its inertia per kilogram, so
the arm's inertia is affine in the mass (:meth:`RobotPlant.payload_free_arm`); the simulation
uses ``mass``, which must lie in the range.

The reference, disturbance and initial state have one entry per joint, as for the paper's arm;
the template puts the reference ``q0 + a sin(w t + phi)`` around the robot's home posture,
inside its joint limits.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeGuard

import numpy as np

from imdob.errors import InputError, unknown_key
from imdob.scenario.actual import PHYSICS_KEYS
from imdob.scenario.expressions import parse_value

if TYPE_CHECKING:
    from imdob.plant.mujoco_arm import MujocoArm
    from imdob.plant.urdf import ArmChanges, UrdfArm

#: The gravity vector of a URDF arm unless the scenario says otherwise (Pinocchio's, ``-z``).
DEFAULT_GRAVITY: tuple[float, float, float] = (0.0, 0.0, -9.81)
#: Keys of ``[plant]`` for a URDF arm, and of its ``[plant.actual]``.
PLANT_KEYS = {"robot", "gravity", "actual"}
ACTUAL_KEYS = {"urdf", "armature", "mass_scale", "payload", *PHYSICS_KEYS}
PAYLOAD_KEYS = {"link", "mass", "com", "inertia", "mass_range"}
#: Template reference: amplitude [rad] (at most; less near a joint limit) and frequency.
TEMPLATE_AMPLITUDE = 0.3
TEMPLATE_FREQUENCY = math.pi / 5
#: Template disturbance: constant and sinusoids at 2, 3, 5 rad/s, as fractions of the effort.
TEMPLATE_DISTURBANCE = ((0.0, 0.04), (2.0, 0.03), (3.0, 0.02), (5.0, 0.015))


@dataclass(frozen=True)
class RobotPlant:
    """The arm of a scenario described by a URDF: the model and how the actual arm differs.

    Parameters
    ----------
    source : str
        A built-in robot name or the absolute path of a URDF file (the model, ``M-bar``).
    gravity : tuple of 3 float
        In the URDF's base frame [m/s^2].
    actual_source : str, optional
        A second URDF for the actual arm (same joints); default: the model's URDF.
    changes : ArmChanges, optional
        Payloads, mass scales and rotor inertias of the actual arm.
    mass_ranges : tuple of (int, float, float)
        ``(payload index, lowest, highest mass [kg])`` for each payload whose mass is an axis of
        the robustness scan (key ``mass_range``); its ``mass`` lies in the range.
    """

    source: str
    gravity: tuple[float, float, float] = DEFAULT_GRAVITY
    actual_source: str | None = None
    changes: ArmChanges | None = None
    mass_ranges: tuple[tuple[int, float, float], ...] = ()

    def arm(self, which: str) -> UrdfArm:
        """The nominal (``M-bar``) or actual (``M``) arm; built once and kept."""
        return _build_arm(self, which)

    def payload_free_arm(self, index: int) -> UrdfArm:
        """The actual arm without payload ``index``; built once and kept.

        The joint-space inertia is linear in the links' inertial parameters, and a payload of
        mass ``m`` with its centre of mass and its inertia per kilogram kept has ``m / mass``
        times the parameters of the given one, so with ``M`` the actual arm's inertia and
        ``M_0`` this arm's, ``M(q; m) = M_0(q) + (m / mass) (M(q) - M_0(q))`` exactly.

        Parameters
        ----------
        index : int
            Position of the payload in ``[[plant.actual.payload]]``.

        Returns
        -------
        UrdfArm
        """
        return _build_arm(self, f"without payload {int(index)}")

    def mujoco_arm(self, **options: Any) -> MujocoArm:
        """The actual arm in MuJoCo: its URDF, changes and gravity.

        Parameters
        ----------
        **options
            ``friction``, ``integrator``, ``timestep``: see
            :class:`~imdob.plant.mujoco_arm.MujocoArm`.

        Returns
        -------
        MujocoArm
        """
        from imdob.plant.mujoco_arm import MujocoArm

        source = self.actual_source or self.source
        key = "plant.actual.urdf" if self.actual_source else "plant.robot"
        return MujocoArm.from_robot(
            source, changes=self.changes, gravity=self.gravity, key=key, **options
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain dictionary of the keys (the resolved paths)."""
        data: dict[str, Any] = {"robot": self.source, "gravity": list(self.gravity)}
        if self.actual_source is not None:
            data["actual_urdf"] = self.actual_source
        if self.changes is not None:
            ranges = {i: [low, high] for i, low, high in self.mass_ranges}
            data["payload"] = [
                {"link": p.link, "mass": p.mass, "com": list(p.com), "inertia": list(p.inertia)}
                | ({"mass_range": ranges[i]} if i in ranges else {})
                for i, p in enumerate(self.changes.payloads)
            ]
            data["mass_scale"] = dict(self.changes.mass_scale)
            if self.changes.armature is not None:
                data["armature"] = list(self.changes.armature)
        return data


@functools.lru_cache(maxsize=16)
def _build_arm(plant: RobotPlant, which: str) -> UrdfArm:
    from imdob.plant.robots import load_arm

    if which == "nominal":
        return load_arm(plant.source, gravity=plant.gravity, key="plant.robot")
    source = plant.actual_source or plant.source
    key = "plant.actual.urdf" if plant.actual_source else "plant.robot"
    changes = plant.changes
    if which.startswith("without payload ") and changes is not None:
        index = int(which.rsplit(" ", 1)[1])
        kept = tuple(p for i, p in enumerate(changes.payloads) if i != index)
        changes = dataclasses.replace(changes, payloads=kept)
    return load_arm(source, gravity=plant.gravity, changes=changes, key=key)


def is_robot_plant(plant: Any) -> TypeGuard[Mapping[str, Any]]:
    """Whether a ``[plant]`` table describes a URDF arm (it has ``robot``)."""
    return isinstance(plant, Mapping) and "robot" in plant


def robot_plant_from_mapping(plant: Mapping[str, Any], base: Path | None) -> RobotPlant:
    """Parse the ``[plant]`` table of a URDF arm; relative paths are read from ``base``.

    Parameters
    ----------
    plant : mapping
        The ``[plant]`` table (keys :data:`PLANT_KEYS`).
    base : Path, optional
        Folder of the scenario file (relative URDF paths start there).

    Returns
    -------
    RobotPlant

    Raises
    ------
    InputError
        An unknown key, a value of the wrong type or outside its rule (the key is named).
    """
    from imdob.plant.robots import ROBOTS
    from imdob.plant.urdf import ArmChanges, Payload

    _known(plant, "plant", PLANT_KEYS)
    source = _source(plant["robot"], "plant.robot", base)
    gravity = _vector(plant.get("gravity", list(DEFAULT_GRAVITY)), "plant.gravity", 3)
    actual = plant.get("actual", {})
    if not isinstance(actual, Mapping):
        raise InputError.rule("plant.actual", "be a table", actual)
    _known(actual, "plant.actual", ACTUAL_KEYS)
    actual_source = _source(actual["urdf"], "plant.actual.urdf", base) if "urdf" in actual else None
    flange = ROBOTS[source].flange if source in ROBOTS else None
    payloads = []
    mass_ranges = []
    tables = actual.get("payload", [])
    if not isinstance(tables, list):
        raise InputError.rule("plant.actual.payload", "be an array of tables", tables)
    for i, table in enumerate(tables):
        key = f"plant.actual.payload[{i}]"
        if not isinstance(table, Mapping):
            raise InputError.rule(key, "be a table", table)
        _known(table, key, PAYLOAD_KEYS)
        link = table.get("link", flange)
        if link is None:
            raise InputError.rule(f"{key}.link", "be given for a URDF file's arm", "nothing")
        if "mass" not in table:
            raise InputError.rule(f"{key}.mass", "be given", "nothing")
        payloads.append(
            Payload(
                parse_value(f"{key}.mass", table["mass"]),
                link,
                com=_vector(table.get("com", [0.0, 0.0, 0.0]), f"{key}.com", 3),
                inertia=_vector(table.get("inertia", [0.0] * 6), f"{key}.inertia", 6),
                key=key,
            )
        )
        if "mass_range" in table:
            low, high = _mass_range(table["mass_range"], payloads[-1].mass, f"{key}.mass_range")
            mass_ranges.append((i, low, high))
    scales = actual.get("mass_scale", {})
    if not isinstance(scales, Mapping):
        raise InputError.rule("plant.actual.mass_scale", "be a table {link = k}", scales)
    mass_scale = {k: parse_value(f"plant.actual.mass_scale.{k}", v) for k, v in scales.items()}
    armature = actual.get("armature")
    if armature is not None:
        if not isinstance(armature, list):
            raise InputError.rule("plant.actual.armature", "be an array of numbers", armature)
        armature = tuple(
            parse_value(f"plant.actual.armature[{i}]", a) for i, a in enumerate(armature)
        )
    changes = None
    if payloads or mass_scale or armature is not None:
        changes = ArmChanges(tuple(payloads), mass_scale, armature, key="plant.actual")
    return RobotPlant(
        source,
        gravity,
        actual_source,
        changes,
        tuple(mass_ranges),  # type: ignore[arg-type]
    )


def _mass_range(value: Any, mass: float, key: str) -> tuple[float, float]:
    """``[low, high]`` with ``0 <= low <= mass <= high``, ``low < high``, else one line."""
    rule = f"be [low, high] with 0 <= low <= mass ({mass:g}) <= high and low < high"
    if not isinstance(value, list) or len(value) != 2:
        raise InputError.rule(key, rule, value)
    low, high = (parse_value(f"{key}[{j}]", v) for j, v in enumerate(value))
    if not (0 <= low <= mass <= high and low < high):
        raise InputError.rule(key, rule, value)
    return float(low), float(high)


def robot_template(
    source: str, base: Path | None = None, key: str = "plant.robot"
) -> dict[str, Any]:
    """A complete scenario mapping for a robot, to overlay a user's file on.

    The reference is ``q0 + a sin(w t + phi)`` per joint around the home posture (built-in
    robots) or the middle of the joint limits (a URDF file), with ``a`` at most
    :data:`TEMPLATE_AMPLITUDE` and at most 80 % of the distance to the nearer limit; the
    disturbance is a constant plus sinusoids at 2, 3 and 5 rad/s scaled by each joint's effort
    limit (1 N m where the URDF gives none); the controller is the paper's with sigma = 0.01.

    Parameters
    ----------
    source : str
        A built-in robot name or a URDF path (relative to ``base``).
    base : Path, optional
        Folder relative paths start from.
    key : str
        Where ``source`` came from, for error messages.

    Returns
    -------
    dict
        Parsed-TOML-like mapping (what :func:`robot_template_text` prints).
    """
    from imdob.plant.robots import ROBOTS, load_arm

    resolved = _source(source, key, base)
    arm = load_arm(resolved, key=key)
    lower, upper = _limits(arm)
    if resolved in ROBOTS:
        home = np.array(ROBOTS[resolved].home, dtype=float)
    else:
        home = np.where(np.isfinite(lower + upper), (lower + upper) / 2, 0.0)
    room = np.minimum(home - lower, upper - home)
    amplitude = np.minimum(TEMPLATE_AMPLITUDE, 0.8 * room)
    effort = np.asarray(arm.effort, dtype=float) if arm.effort is not None else np.ones(arm.n)
    effort = np.where(np.isfinite(effort) & (effort > 0), effort, 1.0)
    n = arm.n
    phases = [round(math.pi * i / n, 6) for i in range(n)]
    reference = [
        {
            "offset": round(float(home[i]), 6),
            "sinusoids": [
                {
                    "amplitude": round(float(amplitude[i]), 6),
                    "frequency": "pi/5",
                    "phase": phases[i],
                }
            ],
        }
        for i in range(n)
    ]
    disturbance = []
    for i in range(n):
        offset = round(TEMPLATE_DISTURBANCE[0][1] * float(effort[i]), 6)
        sinusoids = [
            {"amplitude": round(f * float(effort[i]), 6), "frequency": w, "phase": phases[i]}
            for w, f in TEMPLATE_DISTURBANCE[1:]
        ]
        disturbance.append({"offset": offset, "sinusoids": sinusoids})
    q_start = [round(float(home[i] + amplitude[i] * math.sin(phases[i])), 6) for i in range(n)]
    name = resolved if resolved in ROBOTS else Path(resolved).stem
    return {
        "name": name,
        "description": f"{arm.name}: {n} joints from its URDF; template reference and disturbance",
        # a URDF file by its absolute path: the template works wherever it is saved
        # (``imdob scenario --robot u/arm.urdf > cfg/arm.toml``); a relative path in a
        # scenario file is read from the file's folder
        "plant": {
            "robot": resolved if resolved in ROBOTS else str(Path(resolved).resolve()),
            "gravity": list(DEFAULT_GRAVITY),
        },
        "reference": reference,
        "disturbance": disturbance,
        "controller": {"kp": 45.0, "kd": 10.0},
        "observer": {
            "internal_model": {"mu": 50.0, "sigma": 0.01, "frequencies": [0.0, 2.0, 3.0, 5.0]},
            "chen": {"c": 1000.0},
        },
        "initial": {"q": q_start, "dq": [0.0] * n},
        "simulation": {"t_final": 10.0, "samples": 10001, "rtol": 1e-8, "atol": 1e-10},
    }


def robot_template_text(source: str, key: str = "plant.robot") -> str:
    """:func:`robot_template` as TOML, with the optional ``[plant.actual]`` keys as comments.

    Parameters
    ----------
    source : str
        A built-in robot name or a URDF path.
    key : str
        Where ``source`` came from, for error messages.

    Returns
    -------
    str
        TOML that :func:`~imdob.scenario.model.load_scenario` reads back.
    """
    data = robot_template(source, key=key)
    n = len(data["reference"])
    lines = [
        f"# Scenario template for {data['description'].split(':')[0]} "
        "(edit, then imdob report --scenario FILE).",
        "# Angles in rad, torques in N m, time in s.",
        "# name: the report's title and folder (reports/<name>/). Left out, a scenario file is",
        '# named after the file itself (panda.toml -> "panda").',
        f"# name = {_toml(data['name'])}",
        f"# description = {_toml(data['description'])}",
        "",
        "[plant]",
        "# robot: a built-in name or a URDF file (a relative path is read from this file's",
        "# folder; the template writes the absolute path, so it works wherever it is saved)",
        f"robot = {_toml(data['plant']['robot'])}",
        "# gravity in the URDF's base frame [m/s^2] (an arm drawn in the x-y plane: [0, -9.81, 0])",
        f"gravity = {_toml(data['plant']['gravity'])}",
        "",
        "# How the actual arm differs from the model (all optional):",
        "# [plant.actual]",
        '# urdf = "measured.urdf"              # a second URDF with the same joints',
        f"# armature = {_toml([0.0] * n)}   # rotor inertia per joint",
        "# mass_scale = { some_link = 1.1 }     # link mass and inertia times k",
        '# engine = "imdob"                    # or "mujoco" (pip install "imdob[physics]")',
        "# [[plant.actual.payload]]             # a body fixed to a link (default: the flange)",
        "# mass = 1.0",
        "# com = [0.0, 0.0, 0.05]",
        "# inertia = [1e-3, 0.0, 0.0, 1e-3, 0.0, 1e-3]   # ixx ixy ixz iyy iyz izz about the com",
        "# mass_range = [0.0, 2.0]             # masses the robustness check covers (holds mass)",
        "# [plant.actual.friction]             # joint friction; keys left out: the URDF's",
        f"# viscous = {_toml([0.0] * n)}   # b per joint [N m s/rad] (<dynamics damping>)",
        f"# coulomb = {_toml([0.0] * n)}   # f_c per joint [N m] (<dynamics friction>)",
        "# smoothing_velocity = 0.001         # v_s of tanh(q'/v_s) [rad/s]",
        "# [plant.actual.actuator]",
        f"# time_constant = {_toml([0.002] * n)}   # first-order torque lag per joint [s]",
        "",
        "# Reference per joint: offset + sum of amplitude * sin(frequency * t + phase); it must",
        "# stay inside the joint limits.",
    ]
    for section in ("reference", "disturbance"):
        if section == "disturbance":
            lines += ["", "# Disturbance torque per joint (same form)."]
        for entry in data[section]:
            lines += [
                f"[[{section}]]",
                f"offset = {_toml(entry['offset'])}",
                f"sinusoids = {_toml(entry['sinusoids'])}",
            ]
    for section in ("controller", "observer", "initial", "simulation"):
        tables = data[section] if section == "observer" else {"": data[section]}
        for sub, table in tables.items():
            lines += ["", f"[{section}.{sub}]" if sub else f"[{section}]"]
            lines += [f"{k} = {_toml(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def reference_limit_violation(
    arm: UrdfArm, reference: Any, t: np.ndarray
) -> tuple[int, float, float] | None:
    """The first ``(joint, time, value)`` where the reference leaves the joint limits, if any.

    Parameters
    ----------
    arm : UrdfArm
        Supplies ``position_limits``.
    reference : sequence of Signal
        One per joint.
    t : ndarray
        The times checked (the scenario's output grid).

    Returns
    -------
    tuple or None
        ``(joint index, time, value)`` of the earliest violation.
    """
    lower, upper = _limits(arm)
    first: tuple[int, float, float] | None = None
    for i, signal in enumerate(reference):
        values = signal.derivative(t)
        outside = np.flatnonzero((values < lower[i]) | (values > upper[i]))
        if outside.size and (first is None or t[outside[0]] < first[1]):
            first = (i, float(t[outside[0]]), float(values[outside[0]]))
    return first


def _limits(arm: UrdfArm) -> tuple[np.ndarray, np.ndarray]:
    limits = arm.position_limits
    if limits is None:
        return np.full(arm.n, -np.inf), np.full(arm.n, np.inf)
    return np.asarray(limits[0], dtype=float), np.asarray(limits[1], dtype=float)


def _source(value: Any, key: str, base: Path | None) -> str:
    from imdob.plant.robots import ROBOTS

    if not isinstance(value, str) or not value:
        raise InputError.rule(key, "be a robot name or the path of a URDF file", value)
    if value in ROBOTS:
        return value
    if "/" not in value and not value.endswith(".urdf"):
        rule = f"be one of {ROBOTS.listing()} or the path of a URDF file"
        raise InputError.rule(key, rule, value)
    path = Path(value)
    if not path.is_absolute() and base is not None:
        path = base / path
    return str(path.resolve())


def _known(table: Mapping[str, Any], key: str, known: set[str]) -> None:
    for name in table:
        if name not in known:
            raise unknown_key(f"{key}.{name}", name, known)


def _vector(value: Any, key: str, size: int) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != size:
        raise InputError.rule(key, f"be an array of {size} numbers", value)
    return tuple(parse_value(f"{key}[{i}]", v) for i, v in enumerate(value))


def _toml(value: Any) -> str:
    """A TOML value: strings, numbers, arrays and inline tables."""
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(float(value)) if isinstance(value, float) else str(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"no TOML form for {value!r}")
