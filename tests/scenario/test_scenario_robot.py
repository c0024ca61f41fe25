"""Scenarios of URDF arms: the ``[plant] robot`` keys, templates, joint limits, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("example_robot_data")

from imdob.errors import InputError
from imdob.plant.two_link import TwoLinkArm
from imdob.scenario.model import load_scenario, robot_scenario
from imdob.scenario.robot import robot_template_text

DATA = Path(__file__).parents[1] / "data"


def write(tmp_path: Path, text: str, name: str = "arm.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(("robot", "n"), [("panda", 7), ("ur5", 6)])
def test_template_round_trips_and_stays_inside_the_limits(tmp_path, robot, n):
    scenario = load_scenario(write(tmp_path, robot_template_text(robot)))
    assert scenario.n == n and scenario.name == "arm"
    assert scenario.to_dict() | {"name": robot, "description": ""} == robot_scenario(
        robot
    ).to_dict() | {"name": robot, "description": ""}
    arm = scenario.arm("nominal")
    lower, upper = arm.position_limits
    qd = np.array([r.derivative(scenario.time_grid) for r in scenario.reference])
    assert np.all(qd >= lower[:, None]) and np.all(qd <= upper[:, None])
    assert len(scenario.disturbance) == n and len(scenario.q0) == n


def test_a_payload_on_the_flange_adds_its_inertia(tmp_path):
    """The actual arm's M minus the model's is the payload's: a point mass m at the flange
    origin adds m J^T J (J the flange's linear Jacobian), computed here by finite differences
    of the flange position, independently of Pinocchio's crba."""
    import pinocchio as pin

    text = robot_template_text("panda") + (
        "\n[plant.actual]\n[[plant.actual.payload]]\nmass = 1.0\n"
    )
    # the [plant.actual] table must belong to [plant]: move it there
    text = text.replace("\n[plant.actual]\n[[plant.actual.payload]]\nmass = 1.0\n", "\n")
    text = text.replace(
        "gravity = [0.0, 0.0, -9.81]\n",
        "gravity = [0.0, 0.0, -9.81]\n[[plant.actual.payload]]\nmass = 1.0\n",
    )
    scenario = load_scenario(write(tmp_path, text))
    q = np.array(scenario.q0)
    nominal, actual = scenario.arm("nominal"), scenario.arm("actual")
    model = nominal.pinocchio_model()
    data = model.createData()
    frame = model.getFrameId("panda_link8")

    def flange(qq):
        pin.framesForwardKinematics(model, data, qq)
        return data.oMf[frame].translation.copy()

    h = 1e-6
    J = np.column_stack([(flange(q + h * e) - flange(q - h * e)) / (2 * h) for e in np.eye(len(q))])
    added = actual.inertia(q) - nominal.inertia(q)
    np.testing.assert_allclose(added, 1.0 * J.T @ J, atol=1e-7)


def test_the_paper_arm_as_urdf_has_the_two_link_inertia(tmp_path):
    text = (
        f'[plant]\nrobot = "{DATA / "paper_arm_nominal.urdf"}"\ngravity = [0, -9.81, 0]\n'
        f'[plant.actual]\nurdf = "{DATA / "paper_arm_actual.urdf"}"\n'
        "[[reference]]\noffset = 0\nsinusoids = [{amplitude = 0.5, frequency = 1}]\n"
        "[[reference]]\noffset = 1\n"
        "[[disturbance]]\noffset = 1\n[[disturbance]]\noffset = 2\n"
        "[initial]\nq = [0.1, 0.9]\ndq = [0, 0]\n"
    )
    scenario = load_scenario(write(tmp_path, text))
    paper = load_scenario()
    q = np.array([0.3, 1.1])
    for which in ("nominal", "actual"):
        reference = TwoLinkArm(getattr(paper, which), 9.81, "consistent")
        np.testing.assert_allclose(scenario.arm(which).inertia(q), reference.inertia(q), rtol=1e-10)


def test_reference_outside_the_joint_limits_names_joint_and_time(tmp_path):
    text = robot_template_text("panda").replace(
        "offset = -2.35619\nsinusoids = [{ amplitude = 0.3,",
        "offset = -2.35619\nsinusoids = [{ amplitude = 1.0,",
    )
    with pytest.raises(InputError) as info:
        load_scenario(write(tmp_path, text))
    message = str(info.value)
    assert message.startswith("reference[3] must stay inside the limits of joint 'panda_joint4'")
    assert " at t = " in message and "\n" not in message


@pytest.mark.parametrize(
    ("plant", "message"),
    [
        ('robot = "pandas"', "plant.robot must be one of 'panda', 'ur5' or the path of a URDF"),
        ('robot = "no/such.urdf"', "plant.robot must be an existing URDF file"),
        ('robot = "panda"\ngravity = [0, -9.81]', "plant.gravity must be an array of 3 numbers"),
        ('robot = "panda"\nwheels = 4', "unknown scenario key 'plant.wheels'"),
        (
            'robot = "panda"\n[[plant.actual.payload]]\nmass = 1\nlink = "panda_link99"',
            "panda_link99",
        ),
        ('robot = "panda"\n[[plant.actual.payload]]\nmass = -1', "payload[0].mass must be > 0"),
        (
            'robot = "panda"\n[[plant.actual.payload]]\nmass = 1\ninertia = [1, 0, 0, 1, 0, 3]',
            "must satisfy the triangle inequality",
        ),
        ('robot = "panda"\n[plant.actual]\narmature = [0.1, 0.1]', "have one entry per joint (7)"),
        (
            'robot = "panda"\n[[plant.actual.payload]]\nmass = 1\nmass_range = [1.5, 2]',
            "plant.actual.payload[0].mass_range must be [low, high] with 0 <= low <= mass (1) "
            "<= high and low < high, got [1.5, 2]",
        ),
        (
            'robot = "panda"\n[[plant.actual.payload]]\nmass = 1\nmass_range = [-1, 2]',
            "mass_range must be [low, high] with 0 <= low",
        ),
        (
            'robot = "panda"\n[[plant.actual.payload]]\nmass = 1\nmass_range = 2',
            "plant.actual.payload[0].mass_range must be [low, high]",
        ),
    ],
)
def test_bad_robot_keys_are_one_line_naming_the_key(tmp_path, plant, message):
    base = robot_template_text("panda")
    head, rest = base.split("[plant]\n", 1)
    rest = rest.split("\n\n", 1)[1]  # drop the template's own plant keys
    text = head + "[plant]\n" + plant + "\n\n" + rest
    with pytest.raises(InputError) as info:
        load_scenario(write(tmp_path, text)).arm("actual")
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_wrong_number_of_joints_in_the_reference(tmp_path):
    text = '[plant]\nrobot = "ur5"\n[[reference]]\noffset = 0\n'
    with pytest.raises(InputError, match=r"reference must have one entry per joint \(6\)"):
        load_scenario(write(tmp_path, text))
