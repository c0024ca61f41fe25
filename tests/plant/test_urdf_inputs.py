"""Bad input to URDF arms: each is one InputError line naming the key, the value and the rule."""

from __future__ import annotations

from pathlib import Path

import pytest

from imdob.errors import InputError
from imdob.plant.urdf import ArmChanges, Payload, check_inertia

DATA = Path(__file__).parents[1] / "data"
RIG = (DATA / "three_link_planar.urdf").read_text(encoding="utf-8")


def refused(call, *fragments: str) -> str:
    """The message of the InputError ``call()`` raises: one line, containing every fragment."""
    with pytest.raises(InputError) as info:
        call()
    message = str(info.value)
    assert "\n" not in message
    for fragment in fragments:
        assert fragment in message, message
    return message


# --------------------------------------------------------------- no Pinocchio needed
def test_payload_must_be_physical() -> None:
    refused(lambda: Payload(-1.0, "tool"), "payload.mass must be > 0, got -1.0")
    refused(lambda: Payload(0.0, "tool", key="plant.actual.payload"), "plant.actual.payload.mass")
    refused(lambda: Payload(1.0, ""), "payload.link must be a link name")
    refused(lambda: Payload(1.0, "tool", com=(0, 0)), "payload.com must be a list of 3 numbers")
    refused(lambda: Payload(1.0, "tool", com="abc"), "payload.com must be a list of 3 numbers")
    refused(
        lambda: Payload(1.0, "tool", com=(0, float("nan"), 0)),
        "payload.com[1] must be a finite real number",
    )
    refused(
        lambda: Payload(1.0, "tool", inertia=(1, 0, 0, 1, 0, 3)),
        "payload.inertia must satisfy the triangle inequality",
        "[1.0, 1.0, 3.0]",
    )
    refused(
        lambda: Payload(1.0, "tool", inertia=(-1, 0, 0, 1, 0, 1)),
        "payload.inertia must be positive semi-definite",
    )


def test_inertia_rules() -> None:
    """A point mass (zero inertia) and a thin rod (a + b = c) are physical; rounding in the last
    digits of a URDF does not make a tensor unphysical."""
    check_inertia("i", (0, 0, 0, 0, 0, 0))
    check_inertia("i", (0, 0, 0, 1, 0, 1))
    check_inertia("i", (1, 0, 0, 1, 0, 2 * (1 + 1e-12)))
    refused(lambda: check_inertia("i", (1, 0, 0, 1, 0, 2.001)), "i must satisfy the triangle")


def test_changes_must_be_physical() -> None:
    refused(
        lambda: ArmChanges(mass_scale={"link2": 0.0}, key="plant.actual"),
        "plant.actual.mass_scale.link2 must be > 0, got 0.0",
    )
    refused(lambda: ArmChanges(armature=(0.1, -0.2)), "changes.armature[1] must be >= 0, got -0.2")
    refused(lambda: ArmChanges(payloads=("tool",)), "changes.payload must be a Payload")


def test_missing_file() -> None:
    from imdob.plant.urdf import UrdfArm

    refused(
        lambda: UrdfArm.from_urdf(DATA / "missing.urdf", key="plant.nominal.urdf"),
        "plant.nominal.urdf must be an existing URDF file",
        "missing.urdf",
    )
    refused(lambda: UrdfArm.from_urdf(DATA), "must be an existing URDF file")


# --------------------------------------------------------------- with Pinocchio
@pytest.fixture
def urdf_arm():
    pytest.importorskip("pinocchio")
    from imdob.plant.urdf import UrdfArm

    return UrdfArm


def test_text_that_does_not_parse(urdf_arm, tmp_path: Path) -> None:
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>", encoding="utf-8")
    refused(lambda: urdf_arm.from_urdf(bad), "plant.urdf must be a URDF that parses", "bad.urdf")
    refused(lambda: urdf_arm.from_xml("<sdf/>"), "root element <robot>, not <sdf>")
    binary = tmp_path / "binary.urdf"
    binary.write_bytes(b"\xff\xfe\x00")
    refused(lambda: urdf_arm.from_urdf(binary), "must be a readable UTF-8 file")


def test_pinocchio_refusal_is_one_line_and_nothing_on_stderr(urdf_arm, capfd) -> None:
    """urdfdom prints its errors to the C stderr, several lines each: they become the reason of
    one message, and nothing reaches the terminal."""
    no_limits = RIG.replace('<limit lower="-2.4" upper="2.4" effort="40" velocity="3"/>', "")
    message = refused(
        lambda: urdf_arm.from_xml(no_limits, source="rig.urdf"),
        "plant.urdf must be a URDF Pinocchio can read",
        "Joint [joint2] is of type REVOLUTE but it does not specify limits",
        "got 'rig.urdf'",
    )
    assert "line" not in message.split("(")[1]  # urdfdom's source position is dropped
    captured = capfd.readouterr()
    assert captured.err == "" and captured.out == ""


def test_continuous_joint_is_refused(urdf_arm) -> None:
    text = RIG.replace('name="joint2" type="revolute"', 'name="joint2" type="continuous"')
    refused(
        lambda: urdf_arm.from_xml(text),
        "plant.urdf joint 'joint2' must be revolute or prismatic",
        "nq = 2, nv = 1",
        "got 'continuous'",
    )


def test_unphysical_link_in_the_urdf(urdf_arm) -> None:
    refused(
        lambda: urdf_arm.from_xml(RIG.replace('mass value="1.5"', 'mass value="-1.5"')),
        "plant.urdf link 'link2' mass must be >= 0, got -1.5",
    )
    refused(
        lambda: urdf_arm.from_xml(RIG.replace('ixx="0.0003"', 'ixx="0.05"')),
        "plant.urdf link 'link2' inertia must satisfy the triangle inequality",
    )
    refused(
        lambda: urdf_arm.from_xml(RIG.replace('mass value="1.5"', 'mass value="heavy"')),
        "plant.urdf link 'link2' mass must be a finite real number, got 'heavy'",
    )


def test_changes_must_fit_the_urdf(urdf_arm) -> None:
    refused(
        lambda: urdf_arm.from_xml(
            RIG, changes=ArmChanges(payloads=(Payload(1.0, "flange", key="plant.actual.payload"),))
        ),
        "plant.actual.payload.link must be a link of the URDF ('base', 'link1', 'link2', "
        "'link3', 'tool'), got 'flange'",
    )
    refused(
        lambda: urdf_arm.from_xml(RIG, changes=ArmChanges(mass_scale={"link9": 2.0})),
        "changes.mass_scale must name links of the URDF",
        "got 'link9'",
    )
    refused(
        lambda: urdf_arm.from_xml(RIG, changes=ArmChanges(mass_scale={"tool": 2.0})),
        "changes.mass_scale must name a link with a mass > 0 in the URDF, got 'tool'",
    )
    refused(
        lambda: urdf_arm.from_xml(RIG, changes=ArmChanges(armature=(0.1, 0.1))),
        "changes.armature must have one entry per joint (3), got [0.1, 0.1]",
    )
    refused(
        lambda: urdf_arm.from_xml(RIG, gravity=(0, -9.81)),
        "plant.gravity must be a list of 3 numbers",
    )
    refused(
        lambda: urdf_arm.from_xml(RIG, locked={"joint9": 0.0}),
        "plant.urdf locked joint must be a joint of the URDF",
        "got 'joint9'",
    )


def test_an_arm_without_inertia_about_a_joint(urdf_arm) -> None:
    """A massless last link makes M singular: refused, naming the joint."""
    text = RIG.replace('mass value="0.8"', 'mass value="0"').replace(
        'ixx="0.00016" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"',
        'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"',
    )
    refused(
        lambda: urdf_arm.from_xml(text),
        "plant.urdf must give a positive definite inertia matrix",
        "joint 'joint3'",
    )


def test_unknown_robot_name() -> None:
    pytest.importorskip("pinocchio")
    from imdob.plant.robots import load_arm

    refused(
        lambda: load_arm("franka", key="--robot"),
        "--robot must be one of 'panda', 'ur5' or the path of a URDF file, got 'franka'",
    )
    refused(lambda: load_arm("arms/franka.urdf"), "plant.robot must be an existing URDF file")
