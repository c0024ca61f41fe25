"""Section 1 of the report: the scenario's parameters, gains, signals and solver settings.

The arm is the paper's 2-link arm (its link table) or a URDF arm: the robot, its joints with
their limits and effort, and how the actual arm differs from the model.
"""

from __future__ import annotations

from typing import Any

from imdob.report.document import Block, Paragraph, Table
from imdob.report.sections.common import SectionOutput, complex_text, fmt, opt
from imdob.scenario.model import Scenario, Signal
from imdob.scenario.robot import RobotPlant

#: Link parameters in table order, with their units.
_LINKS = (
    ("m1", "kg"),
    ("m2", "kg"),
    ("l1", "m"),
    ("l2", "m"),
    ("lc1", "m"),
    ("lc2", "m"),
    ("I1", "kg m^2"),
    ("I2", "kg m^2"),
)


def signal_text(signal: Signal, unit: str) -> str:
    """A signal as text, ``offset + A sin(w t + phi)`` and further terms, then the unit.

    Numbers in the report's format: ``0.1 + 0.5 sin(2 t + 0) + ... [rad]``.
    """
    terms = [fmt(signal.offset)] if signal.offset else []
    terms += [
        f"{fmt(s.amplitude)} sin({fmt(s.frequency)} t + {fmt(s.phase)})" for s in signal.sinusoids
    ]
    return (" + ".join(terms) or "0") + f" [{unit}]"


def scenario_section(scenario: Scenario, context: dict[str, Any]) -> SectionOutput:
    """1. Scenario: parameter tables, gains, reference, disturbance, solver settings.

    Parameters
    ----------
    scenario : Scenario
        Its parameters are what the section prints.
    context : dict
        Not read: the section needs no earlier result.

    Returns
    -------
    SectionOutput
        The arm's tables (:func:`robot_blocks` for a URDF arm), then controller, signals and
        solver settings; no data (``results.json`` has the scenario under its own key).
    """
    if scenario.robot is not None:
        plant: tuple[Block, ...] = robot_blocks(scenario, scenario.robot)
    else:
        nominal, actual = scenario.nominal, scenario.actual
        plant = (
            Table(
                ("parameter", "unit", "nominal (model)", "actual (plant)"),
                tuple((k, u, fmt(getattr(nominal, k)), fmt(getattr(actual, k))) for k, u in _LINKS),
                caption=f"Link parameters (gravity {fmt(scenario.gravity)} m/s^2, "
                f"inertia model `{scenario.inertia_model}`)",
            ),
        )
    outer = (
        "computed torque (eq. 4)",
        "[controller]",
        f"kp = {fmt(scenario.kp)}, kd = {fmt(scenario.kd)}",
    )
    gains = Table(
        ("observer", "table", "parameters"),
        (
            outer,
            *(
                (o.label, f"[observer.{o.table}]", _parameters(o.to_table()))
                for o in scenario.observers
            ),
        ),
        caption="Controller: the outer loop, shared, and each observer's parameters",
    )
    signals = Table(
        ("joint", "reference q_d", "disturbance tau_d"),
        tuple(
            (str(i + 1), signal_text(r, "rad"), signal_text(d, "N m"))
            for i, (r, d) in enumerate(zip(scenario.reference, scenario.disturbance, strict=True))
        ),
        caption="Reference and disturbance (phases in rad)",
    )
    solver = Table(
        ("q(0) [rad]", "q'(0) [rad/s]", "horizon [s]", "samples", "rtol", "atol"),
        (
            (
                ", ".join(fmt(v) for v in scenario.q0),
                ", ".join(fmt(v) for v in scenario.dq0),
                fmt(scenario.t_final),
                str(scenario.samples),
                fmt(scenario.rtol),
                fmt(scenario.atol),
            ),
        ),
        caption="Initial state and simulation settings",
    )
    return SectionOutput((*plant, gains, signals, solver))


def robot_blocks(scenario: Scenario, robot: RobotPlant) -> tuple[Block, ...]:
    """The arm of a URDF scenario: robot, joints with limits and effort, the actual arm.

    Parameters
    ----------
    scenario : Scenario
        Its nominal and actual arms (Pinocchio).
    robot : RobotPlant
        Its ``[plant]`` keys.

    Returns
    -------
    tuple of Block
        A paragraph (robot, source, gravity, masses), the joint table and the table of how the
        actual arm differs from the model (or a sentence saying it does not).
    """
    nominal, actual = scenario.arm("nominal"), scenario.arm("actual")
    lower, upper = nominal.position_limits
    arm = Paragraph(
        f"Arm `{nominal.name}` from `{robot.source}`: {nominal.n} joints, rigid-body dynamics "
        f"by Pinocchio; gravity ({', '.join(fmt(g) for g in robot.gravity)}) m/s^2 in the "
        f"base frame; moving mass {fmt(nominal.total_mass)} kg (model), "
        f"{fmt(actual.total_mass)} kg (actual arm)."
    )
    joints = Table(
        ("joint", "name", "lower [rad]", "upper [rad]", "effort [N m]", "rotor inertia (actual)"),
        tuple(
            (
                str(i + 1),
                name,
                opt(float(lower[i])),
                opt(float(upper[i])),
                opt(float(e)) if e > 0 else "-",
                fmt(float(a)),
            )
            for i, (name, e, a) in enumerate(
                zip(nominal.joint_names, nominal.effort, actual.armature, strict=True)
            )
        ),
        caption="Joints (URDF limits; the effort limit is reported against the torque used in "
        "section 5, not enforced)",
    )
    changes = robot.changes
    rows: list[tuple[str, str]] = []
    if robot.actual_source is not None:
        rows.append(("second URDF", f"`{robot.actual_source}`"))
    if changes is not None:
        rows += [
            (
                f"payload on `{p.link}`",
                f"{fmt(p.mass)} kg, centre of mass ({', '.join(fmt(c) for c in p.com)}) m, "
                f"inertia ({', '.join(fmt(c) for c in p.inertia)}) kg m^2",
            )
            for p in changes.payloads
        ]
        rows += [(f"mass scale of `{link}`", f"x {fmt(k)}") for link, k in changes.mass_scale]
        if changes.armature is not None:
            rows.append(("rotor inertia", ", ".join(fmt(a) for a in changes.armature)))
    if not rows:
        return (
            arm,
            joints,
            Paragraph(
                "The actual arm is the model (no second URDF, payload, mass scale or rotor "
                "inertia in `[plant.actual]`): the inertia error is zero, and only the "
                "disturbance separates the runs from the nominal loop."
            ),
        )
    return (
        arm,
        joints,
        Table(
            ("actual arm", "change"),
            tuple(rows),
            caption="How the actual arm differs from the model (`[plant.actual]`)",
        ),
    )


def _parameters(table: dict[str, Any]) -> str:
    """``key = value`` pairs of an observer's table, numbers by :func:`fmt`."""

    def text(value: Any) -> str:
        if isinstance(value, list):
            return ", ".join(text(v) for v in value)
        if isinstance(value, dict):  # a complex root {re, im}
            return complex_text(complex(value["re"], value["im"]))
        return fmt(value) if isinstance(value, int | float) else str(value)

    return "; ".join(f"{k} = {text(v)}" for k, v in table.items())
