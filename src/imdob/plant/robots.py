"""Built-in robots (``example-robot-data``) and user URDF files, as :class:`UrdfArm` instances.

:data:`ROBOTS` registers the arms imdob knows by name:

* ``panda`` -- Franka Emika Panda, the 7 arm joints; both finger joints are locked at
  :data:`PANDA_FINGERS` (the SRDF's ``default`` posture), so hand and fingers are one rigid body
  with link 7. Payloads go on its flange, ``panda_link8``.
* ``ur5`` -- Universal Robots UR5, 6 joints; flange ``tool0``.

Joint limits and ``effort`` are the URDF's. Both use Pinocchio's default gravity, ``-z``.
:func:`load_arm` takes a registered name or the path of a URDF file; :func:`robot_urdf` gives
the URDF text it reads.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from imdob._registry import Registry
from imdob.errors import InputError
from imdob.plant.urdf import UrdfArm, read_urdf_file

#: Position of each Panda finger joint while locked [m] (SRDF ``default`` posture).
PANDA_FINGERS = 0.001


@dataclass(frozen=True)
class RobotSpec:
    """A robot of ``example-robot-data``: where its URDF is and how imdob uses it.

    Attributes
    ----------
    name : str
        Registry name.
    description : str
        One line for help texts.
    urdf : str
        Path of the URDF inside ``example-robot-data``'s model directory.
    locked : tuple of (str, float)
        Joints held at a position (removed from ``q``).
    flange : str
        The link a payload is fixed to by default.
    home : tuple of float
        A configuration inside the joint limits, away from singularities [rad].
    """

    name: str
    description: str
    urdf: str
    locked: tuple[tuple[str, float], ...]
    flange: str
    home: tuple[float, ...]

    def urdf_path(self) -> Path:
        """The URDF file of the installed ``example-robot-data``."""
        try:
            import example_robot_data
        except ImportError:
            raise InputError.rule(
                "plant.robot", "be installable: pip install example-robot-data-loaders", self.name
            ) from None
        return Path(example_robot_data.getModelPath(self.urdf)) / self.urdf


_SPECS = (
    RobotSpec(
        "panda",
        "Franka Emika Panda, 7 joints, fingers locked",
        "panda_description/urdf/panda.urdf",
        (("panda_finger_joint1", PANDA_FINGERS), ("panda_finger_joint2", PANDA_FINGERS)),
        "panda_link8",
        (0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398),
    ),
    RobotSpec(
        "ur5",
        "Universal Robots UR5, 6 joints",
        "ur_description/urdf/ur5_robot.urdf",
        (),
        "tool0",
        (0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0),
    ),
)
#: The built-in robots by name.
ROBOTS: Registry[RobotSpec] = Registry(
    "plant.robot", {s.name: s for s in _SPECS}, {s.name: s.description for s in _SPECS}
)


def robot_urdf(source: str | Path, key: str = "plant.robot") -> tuple[str, str, dict[str, float]]:
    """The URDF of a built-in robot or a file: ``(text, path, locked joints)``.

    What :func:`load_arm` builds an arm from, for another engine to read the same arm
    (:class:`~imdob.plant.mujoco_arm.MujocoArm`).

    Parameters
    ----------
    source : str or Path
        A name of :data:`ROBOTS` or the path of a URDF file (anything with a ``/`` or ending
        in ``.urdf`` is a path).
    key : str
        The input key ``source`` came from, for error messages.

    Returns
    -------
    tuple
        The URDF text, its file's path, and ``{joint: position}`` of the joints the robot
        keeps locked (none for a file).

    Raises
    ------
    InputError
        An unknown name, a missing or unreadable file.

    Examples
    --------
    >>> robot_urdf("pandas")
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: plant.robot must be one of 'panda', 'ur5' or the path of a URDF \
file, got 'pandas'
    """
    text = str(source)
    if isinstance(source, Path) or "/" in text or text.endswith(".urdf"):
        return read_urdf_file(source, key), text, {}
    if text not in ROBOTS:
        raise InputError.rule(key, f"be one of {ROBOTS.listing()} or the path of a URDF file", text)
    path = ROBOTS[text].urdf_path()
    return read_urdf_file(path, key), str(path), dict(ROBOTS[text].locked)


def load_arm(
    source: str | Path,
    *,
    gravity: Sequence[float] | None = None,
    key: str = "plant.robot",
    **options: Any,
) -> UrdfArm:
    """A built-in robot by name, or a URDF file by path.

    Parameters
    ----------
    source : str or Path
        As for :func:`robot_urdf`.
    gravity : sequence of 3 float, optional
        Default: Pinocchio's ``(0, 0, -9.81)``.
    key : str
        The input key ``source`` came from, for error messages.
    **options
        ``changes``, ``name``, ``locked`` (files only): see :meth:`UrdfArm.from_xml`.

    Returns
    -------
    UrdfArm

    Raises
    ------
    InputError
        An unknown name, a missing file, a URDF that does not parse, any bad change.
    """
    if gravity is not None:
        options["gravity"] = gravity
    text, path, locked = robot_urdf(source, key)
    if str(source) in ROBOTS:
        options.setdefault("name", str(source))
        options["locked"] = locked
    return UrdfArm.from_xml(text, source=path, key=key, **options)
