"""The actual plant beyond its rigid body: friction, actuators and the engine that steps it.

Keys of ``[plant.actual]`` for the paper's arm and for a URDF arm alike (all optional)::

    [plant.actual]
    engine = "mujoco"                  # "imdob" (default: imdob's own dynamics) or "mujoco"

    [plant.actual.friction]            # present: the actual arm has joint friction
    viscous = [0.003, ...]             # b per joint [N m s/rad]; default: URDF damping
    coulomb = [0.5, ...]               # f_c per joint [N m]; default: URDF friction
    stribeck = [0.8, ...]              # static level f_s >= f_c per joint [N m] (optional)
    stribeck_velocity = 0.01           # v_st [rad/s]
    smoothing_velocity = 0.001         # v_s of tanh(q' / v_s) [rad/s]

    [plant.actual.actuator]
    time_constant = [0.002, ...]       # first-order torque lag T_a per joint [s]

A friction table without ``viscous`` or ``coulomb`` takes the URDF's ``<dynamics damping
friction>`` of the actual arm (zero for the paper's arm, which has no URDF); without the table
the actual arm has no friction. The model (``M-bar``) never has friction or lag.
``engine = "mujoco"`` needs the ``physics`` extra (``pip install "imdob[physics]"``).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from imdob.errors import InputError
from imdob.plant.friction import SMOOTHING_VELOCITY, STRIBECK_VELOCITY, ActuatorLag, JointFriction
from imdob.scenario.expressions import parse_value

#: Engines that can step the actual arm: imdob's own dynamics, or MuJoCo.
ENGINES: tuple[str, ...] = ("imdob", "mujoco")
#: Keys of ``[plant.actual.friction]`` and ``[plant.actual.actuator]``.
FRICTION_KEYS = {"viscous", "coulomb", "stribeck", "stribeck_velocity", "smoothing_velocity"}
ACTUATOR_KEYS = {"time_constant"}
#: Keys this module reads from ``[plant.actual]``.
PHYSICS_KEYS = {"engine", "friction", "actuator"}

FRICTION_KEY = "plant.actual.friction"
ACTUATOR_KEY = "plant.actual.actuator"


def _table(value: Any, key: str, known: set[str]) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise InputError.rule(key, "be a table", value)
    for name in value:
        if name not in known:
            raise InputError(
                f"unknown scenario key {key + '.' + name!r} (known keys here: "
                f"{', '.join(sorted(known))})"
            )
    return value


def _numbers(value: Any, key: str, n: int) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != n:
        raise InputError.rule(key, f"be an array of {n} numbers (one per joint)", value)
    return tuple(parse_value(f"{key}[{i}]", v) for i, v in enumerate(value))


def friction_from_mapping(
    table: Any, n: int, viscous: Iterable[float], coulomb: Iterable[float]
) -> JointFriction:
    """Parse ``[plant.actual.friction]``; ``viscous``, ``coulomb`` are the URDF's defaults.

    Parameters
    ----------
    table : mapping
        The table (keys :data:`FRICTION_KEYS`).
    n : int
        Number of joints.
    viscous, coulomb : iterable of float
        Per joint, for the keys the table leaves out.

    Returns
    -------
    JointFriction

    Raises
    ------
    InputError
        An unknown key, a list of the wrong length, a value outside its rule.

    Examples
    --------
    >>> friction_from_mapping({"coulomb": [1.0, 2.0]}, 2, [0.1, 0.1], [0.0, 0.0]).coulomb
    (1.0, 2.0)
    """
    table = _table(table, FRICTION_KEY, FRICTION_KEYS)
    values = {"viscous": tuple(viscous), "coulomb": tuple(coulomb), "stribeck": None}
    for name in values:
        if name in table:
            values[name] = _numbers(table[name], f"{FRICTION_KEY}.{name}", n)
    return JointFriction(
        **values,
        stribeck_velocity=parse_value(
            f"{FRICTION_KEY}.stribeck_velocity", table.get("stribeck_velocity", STRIBECK_VELOCITY)
        ),
        smoothing_velocity=parse_value(
            f"{FRICTION_KEY}.smoothing_velocity",
            table.get("smoothing_velocity", SMOOTHING_VELOCITY),
        ),
        key=FRICTION_KEY,
    )


def actuator_from_mapping(table: Any, n: int) -> ActuatorLag:
    """Parse ``[plant.actual.actuator]`` (``time_constant``, one per joint, required).

    Examples
    --------
    >>> actuator_from_mapping({"time_constant": [0.002, 0.004]}, 2).time_constant
    (0.002, 0.004)
    >>> actuator_from_mapping({}, 2)
    Traceback (most recent call last):
    ...
    imdob.errors.InputError: plant.actual.actuator.time_constant must be given, got 'nothing'
    """
    table = _table(table, ACTUATOR_KEY, ACTUATOR_KEYS)
    if "time_constant" not in table:
        raise InputError.rule(f"{ACTUATOR_KEY}.time_constant", "be given", "nothing")
    key = f"{ACTUATOR_KEY}.time_constant"
    return ActuatorLag(_numbers(table["time_constant"], key, n), key=ACTUATOR_KEY)


def engine_from_mapping(value: Any) -> str:
    """Check ``[plant.actual] engine`` (one of :data:`ENGINES`)."""
    if value not in ENGINES:
        raise InputError.rule("plant.actual.engine", f"be one of {ENGINES}", value)
    return value
