"""Scenarios: every parameter of a design study in one TOML file (paper: Section V, Table I).

The embedded default (``imdob/scenario/data/paper.toml``, printed by ``imdob scenario``) is the
paper's
scenario. A user file is read over it key by key: keys it leaves out keep the paper's values
(``reference`` and ``disturbance`` are replaced whole when given). Numbers may be written as
arithmetic text (``"pi/12 + pi/6"``), evaluated by :mod:`imdob.scenario.expressions` (no ``eval``).
Unknown keys and wrong types are errors naming the key path.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from imdob.errors import (
    InputError,
    require_nonnegative,
    require_open_interval,
    require_positive,
    unknown_key,
)
from imdob.observer import OBSERVERS, InternalModelObserver, Observer
from imdob.observer.base import TableContext
from imdob.plant.base import Manipulator
from imdob.plant.friction import ActuatorLag, FrictionArm, JointFriction
from imdob.plant.mujoco_arm import MujocoArm, mujoco_module
from imdob.plant.two_link import (
    INERTIA_MODELS,
    LinkParameters,
    TwoLinkArm,
    two_link_gravity,
    two_link_urdf,
)
from imdob.scenario.actual import (
    ACTUATOR_KEYS,
    FRICTION_KEYS,
    actuator_from_mapping,
    engine_from_mapping,
    friction_from_mapping,
)
from imdob.scenario.design import TOML_EXAMPLE as DESIGN_TOML
from imdob.scenario.design import DesignRequirements, design_from_mapping
from imdob.scenario.digital import DigitalSettings, digital_from_mapping
from imdob.scenario.expressions import parse_integer, parse_toml, parse_value
from imdob.scenario.robot import (
    RobotPlant,
    is_robot_plant,
    reference_limit_violation,
    robot_plant_from_mapping,
    robot_template,
)

#: Most samples a simulation may store (each costs about 1 kB over a run and its nominal twin).
MAX_SAMPLES = 1_000_000
#: Longest scenario ``name`` in UTF-8 bytes: a folder name (at most 255 bytes on common file
#: systems) with room for the report's ``.NAME.old.xxxxxxxx`` folder beside it.
MAX_NAME_BYTES = 200


def paper_toml_text() -> str:
    """The embedded paper scenario as TOML text."""
    return resources.files("imdob.scenario").joinpath("data/paper.toml").read_text(encoding="utf-8")


@dataclass(frozen=True)
class Sinusoid:
    """``amplitude * sin(frequency * t + phase)``; frequency in rad/s."""

    amplitude: float
    frequency: float
    phase: float = 0.0


@dataclass(frozen=True)
class Signal:
    """``offset + sum_k A_k sin(w_k t + phi_k)``: a reference angle or a disturbance torque."""

    offset: float
    sinusoids: tuple[Sinusoid, ...] = ()

    def derivative(self, t: float | np.ndarray, order: int = 0) -> np.ndarray:
        """The ``order``-th time derivative at ``t`` (``order = 0`` is the value)."""
        t = np.asarray(t, dtype=float)
        out = np.full(t.shape, self.offset if order == 0 else 0.0)
        for s in self.sinusoids:
            # d^k/dt^k sin(w t + phi) = w^k sin(w t + phi + k pi / 2)
            out = out + s.amplitude * s.frequency**order * np.sin(
                s.frequency * t + s.phase + order * math.pi / 2
            )
        return out

    def frequencies(self) -> set[float]:
        """Angular frequencies present (0 for a non-zero constant)."""
        freqs = {s.frequency for s in self.sinusoids if s.amplitude != 0.0}
        if self.offset != 0.0 or any(s.frequency == 0.0 for s in self.sinusoids):
            freqs.add(0.0)
        return freqs


@dataclass(frozen=True)
class Scenario:
    """A complete design study. Build with :func:`load_scenario`; vary with :meth:`replace`,
    and its observers with :meth:`replace_observer` and :meth:`with_observer`.

    Attributes mirror the TOML sections ``plant``, ``reference``, ``disturbance``,
    ``controller`` (the outer loop's ``kp``, ``kd``), ``initial`` and ``simulation`` (see
    ``imdob scenario``); ``friction``, ``actuator`` and ``engine`` are the actual arm's
    (:mod:`imdob.scenario.actual`). The ``[observer.<table>]`` tables are the observers'
    own: :attr:`configured_observers` holds their instances, :meth:`observer` gives one.
    """

    name: str
    description: str
    gravity: float
    inertia_model: str
    nominal: LinkParameters | None
    actual: LinkParameters | None
    reference: tuple[Signal, ...]
    disturbance: tuple[Signal, ...]
    kp: float
    kd: float
    q0: tuple[float, ...]
    dq0: tuple[float, ...]
    t_final: float
    samples: int
    rtol: float
    atol: float
    robot: RobotPlant | None = None
    digital: DigitalSettings | None = None
    #: The observers the scenario configures, one instance each, in registry order: the
    #: internal-model observer and Chen's (:func:`load_scenario` always builds them, from
    #: ``[observer.internal_model]`` and ``[observer.chen]``) and those whose
    #: ``[observer.<table>]`` the file has. Every observer's parameters live in its instance;
    #: :meth:`observer` gives any registered one (the defaults for those not held).
    configured_observers: tuple[Observer, ...] = ()
    friction: JointFriction | None = None
    actuator: ActuatorLag | None = None
    engine: str = "imdob"
    #: The ``[design]`` requirements (:mod:`imdob.scenario.design`), when the file has them.
    design: DesignRequirements | None = None

    def __post_init__(self) -> None:
        if (
            self.name in ("", ".", "..")
            or any(c in self.name for c in "/\\")
            or not self.name.isprintable()
        ):
            raise InputError.rule(
                "name",
                "be a folder name (not '.' or '..'; no '/', '\\' or control characters)",
                self.name,
            )
        if len(self.name.encode("utf-8")) > MAX_NAME_BYTES:
            raise InputError.rule(
                "name",
                f"be at most {MAX_NAME_BYTES} bytes in UTF-8 (a folder name, with room for the "
                f"report's temporary folder; this one has {len(self.name.encode('utf-8'))})",
                self.name,
            )
        require_nonnegative("plant.gravity", self.gravity)  # 0: an arm in a horizontal plane
        if (self.robot is None) != (self.nominal is not None and self.actual is not None):
            raise InputError.rule(
                "plant", "describe either the 2-link arm (nominal, actual) or a robot", self.robot
            )
        if self.inertia_model not in INERTIA_MODELS:
            raise InputError.rule(
                "plant.inertia_model", f"be one of {INERTIA_MODELS}", self.inertia_model
            )
        n = self.n
        for key, seq in (("reference", self.reference), ("disturbance", self.disturbance)):
            if len(seq) != n:
                raise InputError.rule(key, f"have one entry per joint ({n})", len(seq))
        for key, vec in (("initial.q", self.q0), ("initial.dq", self.dq0)):
            if len(vec) != n:
                raise InputError.rule(key, f"have length n = {n}", list(vec))
        if not (self.kp > 0 and self.kd > 0):
            raise InputError(
                "controller.kp, controller.kd must make Ae = [[0, I], [-kp I, -kd I]] Hurwitz "
                f"(kp > 0 and kd > 0), got kp = {self.kp!r}, kd = {self.kd!r}"
            )
        self._check_observers()
        require_positive("simulation.t_final", self.t_final)
        if self.samples < 2:
            raise InputError.rule("simulation.samples", "be >= 2", self.samples)
        if self.samples > MAX_SAMPLES:
            raise InputError.rule(
                "simulation.samples", f"be <= {MAX_SAMPLES} (memory of a run)", self.samples
            )
        require_open_interval("simulation.rtol", self.rtol, 0.0, 1.0)
        require_positive("simulation.atol", self.atol)
        if self.robot is not None:
            self._check_joint_limits()
        if self.digital is not None:
            self.check_digital(self.digital)
        if self.design is not None:
            self.check_digital(self.design.digital, key_path="design")
        self._check_actual_physics()

    def check_digital(
        self, settings: DigitalSettings, horizon: float | None = None, key_path: str = "digital"
    ) -> DigitalSettings:
        """``settings`` checked against this scenario: its joints, the horizon (default
        ``t_final``) and the internal-model observer's frequencies (one line naming the key,
        :meth:`~imdob.scenario.digital.DigitalSettings.validate_for`).

        Returns
        -------
        DigitalSettings
            ``settings``.
        """
        count = len(self.internal_model_observer().internal_model.disturbance.frequencies)
        return settings.validate_for(
            self.n, self.t_final if horizon is None else horizon, count, key_path
        )

    def _check_observers(self) -> None:
        """Registered observers, one instance each (put in registry order), fit for the arm.

        The observers validated their own parameters when they were built; what needs the arm
        (:meth:`~imdob.observer.base.Observer.check_joints`) is checked here.
        """
        observers = tuple(self.configured_observers)
        for i, observer in enumerate(observers):
            OBSERVERS.check_instance(observer, f"configured_observers[{i}]")
        names = [o.name for o in observers]
        for name in names:
            if names.count(name) > 1:
                raise InputError.rule(
                    "configured_observers", "hold at most one instance per observer", name
                )
        order = list(OBSERVERS)
        ordered = tuple(sorted(observers, key=lambda o: order.index(o.name)))
        object.__setattr__(self, "configured_observers", ordered)
        for observer in ordered:
            observer.check_joints(self.n)

    def _check_actual_physics(self) -> None:
        """Friction and lag have one entry per joint; MuJoCo is installed and can model them."""
        for key, part in (
            ("plant.actual.friction", self.friction),
            ("plant.actual.actuator", self.actuator),
        ):
            if part is not None and part.n != self.n:
                raise InputError.rule(key, f"have one entry per joint ({self.n})", part.n)
        if engine_from_mapping(self.engine) != "mujoco":
            return
        if self.robot is None and self.inertia_model != "consistent":
            raise InputError.rule(
                "plant.inertia_model",
                "be 'consistent' for MuJoCo (a rigid body)",
                self.inertia_model,
            )
        if self.friction is not None and self.friction.stribeck is not None:
            raise InputError.rule(
                "plant.actual.friction.stribeck", "be left out for MuJoCo (it has none)", "given"
            )
        mujoco_module()

    def _check_joint_limits(self) -> None:
        """The reference and the initial angles stay inside the URDF's joint limits."""
        assert self.robot is not None  # called for a URDF arm only
        arm = self.robot.arm("nominal")
        found = reference_limit_violation(arm, self.reference, self.time_grid)
        if found is not None:
            joint, t, value = found
            low, high = (float(v[joint]) for v in arm.position_limits)
            raise InputError(
                f"reference[{joint}] must stay inside the limits of joint "
                f"{arm.joint_names[joint]!r} [{low:g}, {high:g}] rad, got {value:.6g} at "
                f"t = {t:.6g} s"
            )
        lower, upper = (np.asarray(v, dtype=float) for v in arm.position_limits)
        for i, q in enumerate(self.q0):
            if not lower[i] <= q <= upper[i]:
                raise InputError.rule(
                    f"initial.q[{i}]",
                    f"be inside the limits of joint {arm.joint_names[i]!r} "
                    f"[{lower[i]:g}, {upper[i]:g}]",
                    q,
                )

    @property
    def n(self) -> int:
        """Number of joints."""
        return 2 if self.robot is None else self.arm("nominal").n

    @property
    def observers(self) -> tuple[Observer, ...]:
        """One instance of every registered observer (:data:`imdob.observer.OBSERVERS`), in
        registry order: the scenario's own (:attr:`configured_observers`) or the defaults of
        its table."""
        return tuple(self.observer(name) for name in OBSERVERS)

    def observer(self, name: str) -> Observer:
        """The scenario's instance of the observer called ``name`` (one line if unknown).

        Examples
        --------
        >>> s = load_scenario()
        >>> s.observer("proposed").sigma, s.observer("chen").c
        (0.001, 1000.0)
        """
        cls = OBSERVERS.choose(name)
        for observer in self.configured_observers:
            if observer.name == name:
                return observer
        return cls.from_table({}, f"observer.{cls.table}", self.observer_context())

    def internal_model_observer(self, name: str = "proposed") -> InternalModelObserver:
        """:meth:`observer`, which must be an internal-model observer (typed; one line for
        another observer)."""
        observer = self.observer(name)
        if not isinstance(observer, InternalModelObserver):
            raise InputError.rule("observer", "be an InternalModelObserver", name)
        return observer

    def with_observer(self, observer: Observer) -> Scenario:
        """A copy holding ``observer`` in place of the scenario's instance of that name.

        Parameters
        ----------
        observer : Observer
            An instance of a registered observer class (one line otherwise).

        Returns
        -------
        Scenario
            Validated again (e.g. a per-joint ``mu`` against the joints).

        Examples
        --------
        >>> from imdob.observer import ChenObserver
        >>> load_scenario().with_observer(ChenObserver(300.0)).observer("chen").c
        300.0
        """
        new = OBSERVERS.check_instance(observer)
        kept = tuple(o for o in self.configured_observers if o.name != new.name)
        return dataclasses.replace(self, configured_observers=(*kept, new))

    def replace_observer(self, name: str, **changes: Any) -> Scenario:
        """A copy with some parameters of the observer ``name`` changed, by its own
        :meth:`~imdob.observer.base.Observer.replace` (validated again).

        Examples
        --------
        >>> s = load_scenario().replace_observer("proposed", sigma=0.01)
        >>> s.observer("proposed").internal_model.alpha == load_scenario().observer(
        ...     "proposed").internal_model.alpha
        True
        """
        return self.with_observer(self.observer(name).replace(**changes))

    def observer_context(self) -> TableContext:
        """What an observer's :meth:`~imdob.observer.base.Observer.from_table` may read."""
        return _observer_context(self.reference, self.disturbance)

    def arm(self, which: str) -> Manipulator:
        """The nominal (model, ``M-bar``) or actual (plant, ``M``) arm of the scenario.

        Parameters
        ----------
        which : {"nominal", "actual"}
            Which parameter set.

        Returns
        -------
        Manipulator
            The paper's :class:`~imdob.plant.two_link.TwoLinkArm` with the scenario's gravity
            and ``d1`` reading, or the URDF arm of ``[plant] robot`` (built once, Pinocchio);
            the actual one inside a :class:`~imdob.plant.friction.FrictionArm` when the
            scenario has ``[plant.actual.friction]``.
        """
        if which not in ("nominal", "actual"):
            raise InputError.rule("which", "be 'nominal' or 'actual'", which)
        arm: Manipulator
        if self.robot is not None:
            arm = self.robot.arm(which)
        else:
            # inertia_model is one of INERTIA_MODELS (__post_init__), a str to the type checker
            links, model = getattr(self, which), self.inertia_model
            arm = TwoLinkArm(links, self.gravity, model)  # type: ignore[arg-type]
        if which == "actual" and self.friction is not None:
            return FrictionArm(arm, self.friction)
        return arm

    def mujoco_arm(self, timestep: float, integrator: str = "implicitfast") -> MujocoArm:
        """The actual arm in MuJoCo (``[plant.actual] engine = "mujoco"``), with its friction.

        Parameters
        ----------
        timestep : float
            MuJoCo's time step [s]; at most a tenth of the control period, which
            :meth:`~imdob.plant.mujoco_arm.MujocoArm.step` takes whole.
        integrator : {"implicitfast", "RK4"}
            MuJoCo's integrator.

        Returns
        -------
        MujocoArm
            From the robot's URDF (payloads, mass scales, rotor inertias applied) or from
            :func:`~imdob.plant.two_link.two_link_urdf` of the actual links.
        """
        if self.engine != "mujoco":
            raise InputError.rule(
                "plant.actual.engine", "be 'mujoco' for a MuJoCo arm", self.engine
            )
        options: dict[str, Any] = {
            "friction": self.friction,
            "timestep": timestep,
            "integrator": integrator,
        }
        if self.robot is not None:
            return self.robot.mujoco_arm(**options)
        assert self.actual is not None  # a 2-link scenario has both link sets (__post_init__)
        return MujocoArm.from_urdf(
            two_link_urdf(self.actual), gravity=two_link_gravity(self.gravity), **options
        )

    @property
    def time_grid(self) -> np.ndarray:
        """The uniform sample grid on ``[0, t_final]`` where metrics are evaluated."""
        return np.linspace(0.0, self.t_final, self.samples)

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (validated again).

        An observer's parameters are its own: change them with :meth:`replace_observer` or
        :meth:`with_observer` (the fields they once had here are refused with the call to use).
        """
        for old, (table, key) in LEGACY_OBSERVER_KEYS.items():
            if old in changes:
                name = next(c.name for c in OBSERVERS.values() if c.table == table)
                raise TypeError(
                    f"Scenario.replace() takes no {old!r}: it is a parameter of the observer "
                    f"{name!r}; use replace_observer({name!r}, {key}=...)"
                )
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain, JSON-ready dictionary of every parameter (``friction``, ``actuator`` and
        ``engine`` only when the scenario sets them); ``observers`` holds the table of every
        registered observer (:attr:`observers`, by name), as the analyses use them."""
        data = dataclasses.asdict(self)
        data.pop("configured_observers")
        data["robot"] = None if self.robot is None else self.robot.to_dict()
        data["digital"] = None if self.digital is None else self.digital.to_dict()
        for key in ("friction", "actuator", "design"):  # left out when absent: as they were
            part = getattr(self, key)
            if part is None:
                del data[key]
            else:
                data[key] = part.to_dict()
        if self.engine == "imdob":
            del data["engine"]
        data["observers"] = {o.name: o.to_table() for o in self.observers}
        return data


# ---------------------------------------------------------------------------- loading
def load_scenario(path: str | Path | None = None) -> Scenario:
    """Read a scenario TOML file over the embedded paper scenario.

    Parameters
    ----------
    path : str or Path, optional
        The file; ``None`` gives the paper scenario. Keys the file leaves out keep the
        paper's values; a file without ``name`` is named after the file (``mine.toml`` ->
        ``mine``).

    Returns
    -------
    Scenario
        The validated, frozen scenario.

    Raises
    ------
    InputError
        Missing file, invalid TOML (with line and column), unknown key, wrong type or a value
        that breaks a rule; the message names the key path.

    Examples
    --------
    >>> s = load_scenario()
    >>> s.observer("proposed").internal_model.disturbance.frequencies
    (0.0, 2.0, 3.0, 5.0)
    """
    if path is None:
        return scenario_from_mapping(tomllib.loads(paper_toml_text()))
    file = Path(path)
    if not file.is_file():
        raise InputError.rule("--scenario", "be an existing file", str(path))
    try:
        user = parse_toml(file.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"--scenario must be valid TOML, got {str(path)!r}: {exc}") from None
    except UnicodeDecodeError:
        raise InputError.rule("--scenario", "be a UTF-8 text file", str(path)) from None
    except RecursionError:
        raise InputError(
            f"--scenario must be valid TOML, got {str(path)!r}: arrays or tables nested too deeply"
        ) from None
    except OSError as exc:
        raise InputError(
            f"--scenario must be a readable file, got {str(path)!r}: {exc.strerror}"
        ) from None
    for note in move_legacy_keys(user, file.name):
        warnings.warn(note, FutureWarning, stacklevel=2)
    plant = user.get("plant")
    if is_robot_plant(plant):
        base = robot_template(plant["robot"], file.parent)
        base["plant"] = {}  # the user's [plant] is complete: robot, gravity, actual
    else:
        base = tomllib.loads(paper_toml_text())
    merged = _overlay(base, user, "")
    if "name" not in user:
        merged["name"] = file.stem
    if "description" not in user:
        merged["description"] = f"scenario file {file.name}; keys it leaves out take " + (
            f"the template's values (imdob scenario --robot {plant['robot']})"
            if is_robot_plant(plant)
            else "the paper's values (Ha & Back, Section V, Table I)"
        )
    return scenario_from_mapping(merged, file.parent)


def robot_scenario(source: str, key: str = "plant.robot") -> Scenario:
    """The template scenario of a robot, as ``--robot panda`` gives it on every command.

    Parameters
    ----------
    source : str
        A built-in robot name or a URDF path.
    key : str
        Where ``source`` came from, for error messages (``"--robot"``).

    Returns
    -------
    Scenario
        :func:`~imdob.scenario.robot.robot_template`'s scenario.
    """
    return scenario_from_mapping(robot_template(source, Path.cwd(), key), Path.cwd())


def scenario_template_text() -> str:
    """The paper scenario as a TOML template to copy and edit (what ``imdob scenario`` prints).

    The same text as the embedded paper scenario, except that ``name`` and ``description`` are
    commented out with how naming works: a scenario read from a file is named after the file
    (``mine.toml`` -> ``mine``, written to ``reports/mine/``) unless it sets ``name``, so an
    edited copy never writes over the paper's report.

    Returns
    -------
    str
        TOML text that :func:`load_scenario` reads back to the paper's parameters.
    """
    lines = []
    for line in paper_toml_text().splitlines():
        if line.startswith("name = "):
            lines += [
                "# name: the report's title and folder (reports/<name>/). Left out, a scenario",
                '# file is named after the file itself (mine.toml -> "mine").',
                "# " + line,
            ]
        elif line.startswith("description = "):
            lines += [
                "# description: one line for the report. Left out: the file's name and that",
                "# the keys it leaves out take the paper's values.",
                "# " + line,
            ]
        else:
            lines.append(line)
    design = ["", "# The requirements of `imdob design`; uncomment to set them."]
    design += [f"# {line}" for line in DESIGN_TOML.splitlines()]
    return "\n".join(lines + observer_table_comments(load_scenario()) + design) + "\n"


def observer_table_comments(scenario: Scenario) -> list[str]:
    """Commented ``[observer.<table>]`` tables, with the defaults and a line per key, for the
    registered observers the scenario does not configure (scenario templates: those it
    configures, the internal-model observer's and Chen's, are written out)."""
    lines: list[str] = []
    configured = {o.name for o in scenario.configured_observers}
    for observer in scenario.observers:
        if observer.name in configured:
            continue
        lines += ["", f"# {observer.help}; uncomment to change its defaults."]
        lines.append(f"# [observer.{observer.table}]")
        table = observer.to_table()
        for key, doc in observer.keys.items():
            lines.append(f"# {key} = {table[key]!r}   # {doc}")
    return lines


def scenario_from_mapping(data: Mapping[str, Any], base: Path | None = None) -> Scenario:
    """Build and validate a :class:`Scenario` from parsed TOML (a complete mapping).

    Parameters
    ----------
    data : mapping
        Every section of a scenario.
    base : Path, optional
        Folder that relative URDF paths start from (the scenario file's).

    Returns
    -------
    Scenario
    """
    robot_arm = is_robot_plant(data.get("plant"))
    observer_schema = {cls.table: set(cls.keys) for cls in OBSERVERS.values()}
    _check_keys(
        data, "", {**(_ROBOT_SCHEMA if robot_arm else _SCHEMA), "observer": observer_schema}
    )
    plant = data["plant"]
    robot = robot_plant_from_mapping(plant, base) if robot_arm else None
    tables = data.get("observer", {})
    ctrl = data["controller"]
    initial = data["initial"]
    sim = data["simulation"]
    reference = tuple(_signal(r, f"reference[{i}]") for i, r in enumerate(data["reference"]))
    disturbance = tuple(_signal(r, f"disturbance[{i}]") for i, r in enumerate(data["disturbance"]))
    context = _observer_context(reference, disturbance)
    # the older [controller] spelling of the internal-model observer's and Chen's keys
    legacy: dict[str, dict[str, Any]] = {table: {} for table in _ALWAYS_BUILT}
    for old, (table, key) in LEGACY_OBSERVER_KEYS.items():
        if old in ctrl:
            legacy[table][key] = ctrl[old]
    observers = tuple(
        cls.from_table(
            {**legacy.get(cls.table, {}), **tables.get(cls.table, {})},
            f"observer.{cls.table}",
            context,
        )
        for cls in OBSERVERS.values()
        if cls.table in _ALWAYS_BUILT or cls.table in tables
    )
    n = len(reference)
    actual = plant.get("actual", {})
    if "friction" in actual:
        rigid = robot.arm("actual") if robot is not None else None
        friction = friction_from_mapping(
            actual["friction"],
            n,
            rigid.damping if rigid is not None else [0.0] * n,
            rigid.friction if rigid is not None else [0.0] * n,
        )
    else:
        friction = None
    return Scenario(
        name=_string(data["name"], "name"),
        description=_string(data.get("description", ""), "description"),
        gravity=(
            float(np.linalg.norm(robot.gravity))
            if robot is not None
            else parse_value("plant.gravity", plant["gravity"])
        ),
        inertia_model=(
            "consistent"
            if robot is not None
            else _string(plant["inertia_model"], "plant.inertia_model")
        ),
        nominal=None if robot is not None else _links(plant["nominal"], "plant.nominal"),
        actual=None if robot is not None else _links(plant["actual"], "plant.actual"),
        reference=reference,
        disturbance=disturbance,
        kp=parse_value("controller.kp", ctrl["kp"]),
        kd=parse_value("controller.kd", ctrl["kd"]),
        q0=tuple(_number_list(initial["q"], "initial.q")),
        dq0=tuple(_number_list(initial["dq"], "initial.dq")),
        t_final=parse_value("simulation.t_final", sim["t_final"]),
        samples=parse_integer("simulation.samples", sim["samples"]),
        rtol=parse_value("simulation.rtol", sim["rtol"]),
        atol=parse_value("simulation.atol", sim["atol"]),
        robot=robot,
        digital=digital_from_mapping(data["digital"]) if "digital" in data else None,
        configured_observers=observers,
        friction=friction,
        actuator=actuator_from_mapping(actual["actuator"], n) if "actuator" in actual else None,
        engine=actual.get("engine", "imdob"),
        design=design_from_mapping(data["design"], tuple(OBSERVERS)) if "design" in data else None,
    )


#: The keys of ``[observer.internal_model]`` and ``[observer.chen]`` and their older spelling
#: in ``[controller]`` (still read, with a deprecation note, by :func:`load_scenario`).
LEGACY_OBSERVER_KEYS: dict[str, tuple[str, str]] = {
    "mu": ("internal_model", "mu"),
    "sigma": ("internal_model", "sigma"),
    "alpha_poles": ("internal_model", "alpha_poles"),
    "frequencies": ("internal_model", "frequencies"),
    "chen_c": ("chen", "c"),
}
#: The tables :func:`scenario_from_mapping` always builds an observer from (with the paper's
#: defaults for the keys left out): those of the paper's two observers.
_ALWAYS_BUILT = frozenset(table for table, _ in LEGACY_OBSERVER_KEYS.values())


def _observer_context(reference: Sequence[Signal], disturbance: Sequence[Signal]) -> TableContext:
    """What the observers' ``from_table`` read: joints, disturbance frequencies, the parser."""
    found = set().union(*(d.frequencies() for d in disturbance))
    return TableContext(len(reference), tuple(sorted(found)), parse_value)


def move_legacy_keys(user: dict[str, Any], source: str) -> list[str]:
    """Move a file's ``[controller]`` observer keys into their ``[observer.*]`` tables.

    Parameters
    ----------
    user : dict
        The parsed file, changed in place.
    source : str
        The file, for the message.

    Returns
    -------
    list of str
        One deprecation note per key moved.

    Raises
    ------
    InputError
        A key given in both places.
    """
    ctrl = user.get("controller")
    notes: list[str] = []
    if not isinstance(ctrl, dict):
        return notes
    observer = user.setdefault("observer", {})
    if not isinstance(observer, dict):
        return notes
    for old, (table, key) in LEGACY_OBSERVER_KEYS.items():
        if old not in ctrl:
            continue
        target = observer.setdefault(table, {})
        if not isinstance(target, dict):
            continue
        if key in target:
            raise InputError(
                f"controller.{old} and observer.{table}.{key} must not both be given "
                f"(they are the same parameter), got both in {source}"
            )
        target[key] = ctrl.pop(old)
        notes.append(legacy_note(source, f"controller.{old}", f"observer.{table}.{key}"))
    return notes


def legacy_note(source: str, old: str, new: str) -> str:
    """The one-line deprecation note for the old spelling ``old`` of the key ``new``.

    Examples
    --------
    >>> legacy_note("mine.toml", "controller.chen_c", "observer.chen.c")
    'mine.toml: controller.chen_c is deprecated; write it as observer.chen.c (read as such; \
the old spelling goes in the next release)'
    """
    return (
        f"{source}: {old} is deprecated; write it as {new} "
        "(read as such; the old spelling goes in the next release)"
    )


_LINK_KEYS = {"m1", "m2", "l1", "l2", "I1", "I2", "lc1", "lc2"}
_SIGNAL_KEYS = {"offset", "sinusoids"}
_SCHEMA: dict[str, Any] = {
    "name": None,
    "description": None,
    "plant": {
        "gravity": None,
        "inertia_model": None,
        "nominal": _LINK_KEYS,
        "actual": {
            **dict.fromkeys(_LINK_KEYS),
            "engine": None,
            "friction": FRICTION_KEYS,
            "actuator": ACTUATOR_KEYS,
        },
    },
    "reference": [_SIGNAL_KEYS],
    "disturbance": [_SIGNAL_KEYS],
    "controller": {
        k: None for k in ("kp", "kd", "mu", "sigma", "alpha_poles", "frequencies", "chen_c")
    },
    "initial": {"q": None, "dq": None},
    "simulation": {k: None for k in ("t_final", "samples", "rtol", "atol")},
    "digital": None,  # checked by imdob.scenario.digital.digital_from_mapping
    "design": None,  # checked by imdob.scenario.design.design_from_mapping
}
#: A URDF arm's ``[plant]`` is checked by :func:`~imdob.scenario.robot.robot_plant_from_mapping`.
_ROBOT_SCHEMA: dict[str, Any] = {**_SCHEMA, "plant": None}


def _check_keys(data: Any, path: str, schema: Any) -> None:
    """Reject unknown keys and tables where values belong (and vice versa), naming the path."""
    if isinstance(schema, dict | set):
        if not isinstance(data, Mapping):
            raise InputError.rule(path or "scenario", "be a table", data)
        known = set(schema)
        for key in data:
            sub = f"{path}.{key}" if path else key
            if key not in known:
                raise unknown_key(sub, key, known)
            if isinstance(schema, dict):
                _check_keys(data[key], sub, schema[key])
    elif isinstance(schema, list):
        if not isinstance(data, list) or not data:
            raise InputError.rule(path, "be a non-empty array of tables ([[...]])", data)
        for i, item in enumerate(data):
            _check_keys(item, f"{path}[{i}]", schema[0])


def _overlay(base: dict[str, Any], user: Mapping[str, Any], path: str) -> dict[str, Any]:
    merged = dict(base)
    for key, value in user.items():
        if isinstance(value, Mapping) and isinstance(base.get(key), Mapping):
            merged[key] = _overlay(base[key], value, f"{path}{key}.")
        else:
            merged[key] = value
    return merged


def _string(value: Any, key: str) -> str:
    if not isinstance(value, str):
        raise InputError.rule(key, "be a string", value)
    return value


def _number_list(value: Any, key: str) -> list[float]:
    if not isinstance(value, list):
        raise InputError.rule(key, "be an array of numbers", value)
    return [parse_value(f"{key}[{i}]", v) for i, v in enumerate(value)]


def _links(table: Mapping[str, Any], key: str) -> LinkParameters:
    required = ("m1", "m2", "l1", "l2", "I1", "I2")
    missing = [k for k in required if k not in table]
    if missing:
        raise InputError.rule(f"{key}.{missing[0]}", "be given", "nothing")
    values = {k: parse_value(f"{key}.{k}", table[k]) for k in required}
    for k in required:
        require_positive(f"{key}.{k}", values[k])
    for c, length in (("lc1", "l1"), ("lc2", "l2")):
        values[c] = parse_value(f"{key}.{c}", table[c]) if c in table else values[length] / 2
        require_positive(f"{key}.{c}", values[c])
    return LinkParameters(**values)


def _signal(table: Mapping[str, Any], key: str) -> Signal:
    sinusoids = table.get("sinusoids", [])
    if not isinstance(sinusoids, list):
        raise InputError.rule(f"{key}.sinusoids", "be an array of tables", sinusoids)
    parsed = []
    for i, s in enumerate(sinusoids):
        sub = f"{key}.sinusoids[{i}]"
        if not isinstance(s, Mapping):
            raise InputError.rule(sub, "be a table {amplitude, frequency, phase}", s)
        _check_keys(s, sub, {"amplitude", "frequency", "phase"})
        for k in ("amplitude", "frequency"):
            if k not in s:
                raise InputError.rule(f"{sub}.{k}", "be given", "nothing")
        frequency = parse_value(f"{sub}.frequency", s["frequency"])
        if frequency < 0:
            raise InputError.rule(f"{sub}.frequency", "be >= 0", s["frequency"])
        parsed.append(
            Sinusoid(
                parse_value(f"{sub}.amplitude", s["amplitude"]),
                frequency,
                parse_value(f"{sub}.phase", s.get("phase", 0.0)),
            )
        )
    return Signal(parse_value(f"{key}.offset", table.get("offset", 0.0)), tuple(parsed))


def signals_at(signals: Sequence[Signal], t: float | np.ndarray, order: int = 0) -> np.ndarray:
    """Stack the ``order``-th derivatives of per-joint signals: shape ``(n,) + t.shape``."""
    return np.array([s.derivative(t, order) for s in signals])
