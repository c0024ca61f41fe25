"""MuJoCo as the actual arm, cross-checked against Pinocchio (imdob's UrdfArm) (issue 20).

Tolerances:

* ``M`` and ``N``: both engines run recursive rigid-body algorithms in double precision on the
  same inertial parameters (MuJoCo diagonalizes each inertia tensor first), so they differ by
  rounding, a few ``eps`` times the matrix norm per body in the chain (measured 2e-15 relative
  on the Panda and the UR5). ``1e-12`` of the norm is 500 times that and still catches any
  parameter difference a URDF's digits could carry.
* A step: MuJoCo's ``RK4`` is the classical 4-stage method with the torque held over the step,
  the same method as the reference here, so at the same ``h`` the two trajectories differ only
  by rounding, ~ ``eps`` per step grown by ``exp(L T)`` (``L ~ 30 / s``, ``T = 0.1 s``: a factor
  20) over 1000 steps: ~ 1e-12 (measured 1.6e-13 on the Panda's rates); the test allows
  ``1e-10``. ``implicitfast`` is first order: its error must halve with ``h`` (ratio 2 +- 10 %).
"""

from __future__ import annotations

import importlib.util
import pickle
import sys
import time

import numpy as np
import pytest

from imdob.cli import main
from imdob.errors import InputError
from imdob.plant.friction import FrictionArm, JointFriction
from imdob.plant.two_link import TwoLinkArm, two_link_gravity, two_link_urdf
from imdob.scenario.model import load_scenario

HAS_MUJOCO = importlib.util.find_spec("mujoco") is not None
HAS_ROBOTS = all(importlib.util.find_spec(m) for m in ("pinocchio", "example_robot_data"))
needs_mujoco = pytest.mark.skipif(
    not HAS_MUJOCO, reason='MuJoCo is not installed (pip install "imdob[physics]")'
)
needs_robots = pytest.mark.skipif(
    not HAS_ROBOTS, reason='Pinocchio robots are not installed (pip install "imdob[robots]")'
)
RELATIVE = 1e-12
SAME_METHOD = 1e-10
CONFIGURATIONS = 100

SLIDER = (
    '<robot name="slider"><link name="base"/><link name="block"><inertial>'
    '<mass value="2.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
    '</inertial></link><joint name="x" type="prismatic"><parent link="base"/>'
    '<child link="block"/><axis xyz="1 0 0"/>'
    '<limit effort="1" velocity="1" lower="-10" upper="10"/></joint></robot>'
)


def configurations(arm, rng):
    lower, upper = (np.clip(v, -np.pi, np.pi) for v in arm.position_limits)
    for _ in range(CONFIGURATIONS):
        yield rng.uniform(lower, upper), rng.uniform(-2.0, 2.0, arm.n)


def rk4(arm, q, dq, tau, h, steps):
    """The classical RK4 on ``q'' = arm.acceleration(q, q', tau)``, ``tau`` held."""
    n = arm.n
    x = np.concatenate([q, dq])

    def f(x):
        return np.concatenate([x[n:], arm.acceleration(x[:n], x[n:], tau)])

    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x[:n], x[n:]


def run(arm, q, dq, tau, period, t_end):
    for _ in range(round(t_end / period)):
        q, dq = arm.step(q, dq, tau, period)
    return q, dq


# ----------------------------------------------------------------------------- the paper's URDF
@needs_robots
def test_two_link_urdf_on_pinocchio_is_the_papers_arm():
    from imdob.plant.urdf import UrdfArm

    paper = load_scenario().arm("actual")
    urdf = UrdfArm.from_xml(two_link_urdf(paper.links), gravity=two_link_gravity(paper.g))
    rng = np.random.default_rng(20)
    for _ in range(CONFIGURATIONS):
        q, dq = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-3.0, 3.0, 2)
        M = paper.inertia(q)
        assert np.abs(urdf.inertia(q) - M).max() <= RELATIVE * np.linalg.norm(M, 2)
        N = paper.bias(q, dq)
        assert np.abs(urdf.bias(q, dq) - N).max() <= RELATIVE * np.linalg.norm(N)
    assert urdf.joint_names == paper.joint_names


# ----------------------------------------------------------------------------- M and N
@needs_mujoco
@needs_robots
@pytest.mark.parametrize("robot", ["panda", "ur5"])
def test_mass_matrix_and_bias_match_pinocchio(robot):
    from imdob.plant.mujoco_arm import MujocoArm
    from imdob.plant.robots import load_arm

    pinocchio_arm = load_arm(robot)
    mujoco_arm = MujocoArm.from_robot(robot)  # no armature, no damping
    assert mujoco_arm.joint_names == pinocchio_arm.joint_names
    rng = np.random.default_rng(7)
    worst_m = worst_n = 0.0
    for q, dq in configurations(pinocchio_arm, rng):
        M = pinocchio_arm.inertia(q)
        worst_m = max(worst_m, np.abs(mujoco_arm.inertia(q) - M).max() / np.linalg.norm(M, 2))
        N = pinocchio_arm.bias(q, dq)
        worst_n = max(worst_n, np.abs(mujoco_arm.bias(q, dq) - N).max() / np.linalg.norm(N))
    print(f"{robot}: max relative difference M {worst_m:.2g}, N {worst_n:.2g}")
    assert worst_m <= RELATIVE and worst_n <= RELATIVE


@needs_mujoco
@needs_robots
def test_payload_armature_and_gravity_reach_mujoco_as_pinocchio(tmp_path):
    path = tmp_path / "panda.toml"
    path.write_text(
        "[plant]\nrobot = 'panda'\ngravity = [0.5, 0.0, -9.81]\n[plant.actual]\n"
        "engine = 'mujoco'\narmature = [0.1, 0.1, 0.1, 0.05, 0.05, 0.02, 0.02]\n"
        "[[plant.actual.payload]]\nmass = 1.0\ncom = [0.0, 0.02, 0.05]\n"
        "inertia = [1e-3, 0.0, 0.0, 1e-3, 0.0, 2e-3]\n",
        encoding="utf-8",
    )
    s = load_scenario(path)
    pinocchio_arm, mujoco_arm = s.arm("actual"), s.mujoco_arm(1e-4)
    rng = np.random.default_rng(8)
    for q, dq in configurations(pinocchio_arm, rng):
        M = pinocchio_arm.inertia(q)
        assert np.abs(mujoco_arm.inertia(q) - M).max() <= RELATIVE * np.linalg.norm(M, 2)
        N = pinocchio_arm.bias(q, dq)
        assert np.abs(mujoco_arm.bias(q, dq) - N).max() <= RELATIVE * np.linalg.norm(N)


@needs_mujoco
@needs_robots
def test_locked_revolute_joints_fold_into_the_origin_as_pinocchio_reduces_them():
    """The UR5's joints have rotated origins (``rpy``): locking two of them exercises both."""
    from imdob.plant.mujoco_arm import MujocoArm
    from imdob.plant.robots import robot_urdf
    from imdob.plant.urdf import UrdfArm

    text, _, _ = robot_urdf("ur5")
    locked = {"elbow_joint": 1.1, "wrist_2_joint": -0.7}
    pinocchio_arm = UrdfArm.from_xml(text, locked=locked)
    mujoco_arm = MujocoArm.from_urdf(text, locked=locked)
    assert mujoco_arm.joint_names == pinocchio_arm.joint_names and mujoco_arm.n == 4
    rng = np.random.default_rng(10)
    for q, dq in configurations(pinocchio_arm, rng):
        M = pinocchio_arm.inertia(q)
        assert np.abs(mujoco_arm.inertia(q) - M).max() <= RELATIVE * np.linalg.norm(M, 2)
        N = pinocchio_arm.bias(q, dq)
        assert np.abs(mujoco_arm.bias(q, dq) - N).max() <= RELATIVE * np.linalg.norm(N)
    with pytest.raises(InputError, match="locked joint must be a revolute or prismatic joint"):
        MujocoArm.from_urdf(text, locked={"no_such_joint": 0.0})


@needs_mujoco
def test_two_link_arm_in_mujoco_is_the_papers_arm(tmp_path):
    path = tmp_path / "paper.toml"
    path.write_text("[plant.actual]\nengine = 'mujoco'\n", encoding="utf-8")
    s = load_scenario(path)
    paper, mujoco_arm = s.arm("actual"), s.mujoco_arm(1e-4)
    assert isinstance(paper, TwoLinkArm) and mujoco_arm.n == 2
    rng = np.random.default_rng(9)
    for _ in range(CONFIGURATIONS):
        q, dq = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-3.0, 3.0, 2)
        M = paper.inertia(q)
        assert np.abs(mujoco_arm.inertia(q) - M).max() <= RELATIVE * np.linalg.norm(M, 2)
        N = paper.bias(q, dq)
        assert np.abs(mujoco_arm.bias(q, dq) - N).max() <= RELATIVE * np.linalg.norm(N)


# ----------------------------------------------------------------------------- steps
@needs_mujoco
@needs_robots
@pytest.mark.parametrize("robot", ["panda", "ur5"])
def test_rk4_step_matches_rk4_of_pinocchio_forward_dynamics(robot):
    from imdob.plant.mujoco_arm import MujocoArm
    from imdob.plant.robots import ROBOTS, load_arm

    pinocchio_arm = load_arm(robot)
    q0, dq0 = np.array(ROBOTS[robot].home), np.linspace(-1.0, 1.0, pinocchio_arm.n)
    tau = np.linspace(-2.0, 2.0, pinocchio_arm.n)
    h = 1e-4
    mujoco_arm = MujocoArm.from_robot(robot, integrator="RK4", timestep=h)
    q, dq = run(mujoco_arm, q0, dq0, tau, 10 * h, 0.1)
    q_ref, dq_ref = rk4(pinocchio_arm, q0, dq0, tau, h, 1000)
    assert np.abs(q_ref - q0).max() > 0.5  # the arm moves (falls) a lot in 0.1 s
    assert np.abs(q - q_ref).max() <= SAME_METHOD and np.abs(dq - dq_ref).max() <= SAME_METHOD

    errors = []
    for step in (h, h / 2):
        fast = MujocoArm.from_robot(robot, timestep=step)  # implicitfast
        errors.append(np.abs(run(fast, q0, dq0, tau, 10 * step, 0.1)[0] - q_ref).max())
    print(f"{robot}: implicitfast error at h = {h:g} s: {errors[0]:.2g} rad")
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.1)


@needs_mujoco
@needs_robots
def test_viscous_damping_maps_to_mujoco_damping():
    from imdob.plant.mujoco_arm import MujocoArm
    from imdob.plant.robots import ROBOTS, load_arm

    friction = JointFriction([0.5] * 6, [0.0] * 6)
    rigid = load_arm("ur5")
    q0, dq0, tau = np.array(ROBOTS["ur5"].home), np.linspace(-1.0, 1.0, 6), np.zeros(6)
    h = 1e-4
    damped = MujocoArm.from_robot("ur5", integrator="RK4", timestep=h, friction=friction)
    dq = run(damped, q0, dq0, tau, 10 * h, 0.1)[1]
    dq_ref = rk4(FrictionArm(rigid, friction), q0, dq0, tau, h, 1000)[1]
    assert np.abs(dq - dq_ref).max() <= SAME_METHOD
    assert np.abs(dq - rk4(rigid, q0, dq0, tau, h, 1000)[1]).max() > 1e-2  # damping acts


@needs_mujoco
def test_coulomb_friction_loss_on_a_slider_matches_the_closed_form():
    """A 2 kg block at 1 m/s with ``f_c = 4 N`` decelerates at 2 m/s^2 and stops at 0.25 m.

    MuJoCo's friction loss is a soft constraint: it stops the block within 1e-4 m/s and holds
    it under half of ``f_c`` while creeping ~ 1e-3 m/s (measured 6e-5 m/s and 1.06e-3 m/s).
    """
    from imdob.plant.mujoco_arm import MujocoArm

    mass, fc, v0 = 2.0, 4.0, 1.0
    arm = MujocoArm.from_urdf(SLIDER, gravity=(0, 0, 0), friction=JointFriction([0.0], [fc]))
    q, dq, v = np.zeros(1), np.array([v0]), []
    for _ in range(1000):
        q, dq = arm.step(q, dq, np.zeros(1), 1e-3)
        v.append(dq[0])
    t = 1e-3 * np.arange(1, 1001)
    sliding = t < 0.45
    assert np.allclose(np.array(v)[sliding], v0 - fc / mass * t[sliding], atol=1e-10)
    assert np.abs(np.array(v)[t > 0.55]).max() < 1e-4
    assert q[0] == pytest.approx(mass * v0**2 / (2 * fc), abs=1e-3)
    q, dq = run(arm, np.zeros(1), np.zeros(1), np.array([0.5 * fc]), 1e-3, 0.1)
    assert abs(dq[0]) < 2e-3


# ----------------------------------------------------------------------------- interface
@needs_mujoco
def test_bad_mujoco_inputs_are_one_line(tmp_path):
    from imdob.plant.mujoco_arm import MujocoArm

    arm = MujocoArm.from_urdf(SLIDER, timestep=1e-4)
    with pytest.raises(InputError, match=r"dt must be a whole number >= 10 of MuJoCo time steps"):
        arm.step(np.zeros(1), np.zeros(1), np.zeros(1), 5e-4)
    massless = SLIDER.replace('<mass value="2.0"/>', '<mass value="0.0"/>').replace(
        '<inertia ixx="0.01" iyy="0.01" izz="0.01"', '<inertia ixx="0" iyy="0" izz="0"'
    )
    with pytest.raises(InputError, match=r"must be a URDF MuJoCo can read \(Error: mass") as e:
        MujocoArm.from_urdf(massless)
    assert "\n" not in str(e.value)
    with pytest.raises(InputError, match="integrator must be one of"):
        MujocoArm.from_urdf(SLIDER, integrator="Euler")
    with pytest.raises(InputError, match="stribeck must be left out for MuJoCo"):
        MujocoArm.from_urdf(SLIDER, friction=JointFriction([0.0], [1.0], stribeck=[2.0]))
    path = tmp_path / "s.toml"
    path.write_text(
        "[plant.actual]\nengine = 'mujoco'\n[plant.actual.friction]\ncoulomb = [1, 1]\n"
        "stribeck = [2, 2]\n",
        encoding="utf-8",
    )
    with pytest.raises(InputError, match=r"plant\.actual\.friction\.stribeck must be left out"):
        load_scenario(path)
    with pytest.raises(InputError, match="engine must be 'mujoco' for a MuJoCo arm"):
        load_scenario().mujoco_arm(1e-4)


@needs_mujoco
def test_mujoco_arm_pickles_and_states_its_integrator():
    from imdob.plant.mujoco_arm import MujocoArm

    arm = MujocoArm.from_urdf(SLIDER, friction=JointFriction([0.1], [0.2]), timestep=1e-4)
    copy = pickle.loads(pickle.dumps(arm))
    start = (np.zeros(1), np.array([0.5]), np.array([0.3]), 1e-3)
    assert all(
        np.array_equal(a, b) for a, b in zip(arm.step(*start), copy.step(*start), strict=True)
    )
    assert "integrator implicitfast, time step 0.0001 s" in copy.description


@needs_mujoco
def test_a_torque_per_mujoco_step_is_held_over_that_step_only():
    from imdob.plant.mujoco_arm import MujocoArm

    arm = MujocoArm.from_urdf(SLIDER, gravity=(0, 0, 0), integrator="RK4", timestep=1e-4)
    start = np.zeros(1), np.zeros(1)
    held = arm.step(*start, np.array([2.0]), 1e-3)
    assert np.array_equal(arm.step(*start, np.full((10, 1), 2.0), 1e-3)[1], held[1])
    ramp = np.linspace(0.0, 3.6, 10)[:, None]  # force 0.4 k N over step k of 1e-4 s
    q, dq = arm.step(*start, ramp, 1e-3)
    # a 2 kg block: v = sum(F_k h) / m, x = sum over steps of the exact motion under F_k
    h, F = 1e-4, ramp[:, 0]
    v_ref = np.cumsum(F * h / 2.0)
    x_ref = sum(v0 * h + F_k / 2.0 * h**2 / 2 for v0, F_k in zip([0, *v_ref[:-1]], F, strict=True))
    assert dq[0] == pytest.approx(v_ref[-1], rel=1e-12) and q[0] == pytest.approx(x_ref, rel=1e-12)
    with pytest.raises(InputError, match=r"tau must have shape \(1,\) or \(10, 1\)"):
        arm.step(*start, np.zeros((9, 1)), 1e-3)


@needs_mujoco
@needs_robots
def test_step_cost_of_the_panda_is_printed():
    """Not a benchmark (the machine is shared): the figure the report states."""
    from imdob.plant.mujoco_arm import MujocoArm
    from imdob.plant.robots import ROBOTS

    arm = MujocoArm.from_robot("panda", timestep=1e-4)
    q, dq, tau = np.array(ROBOTS["panda"].home), np.zeros(7), np.zeros(7)
    start = time.perf_counter()
    for _ in range(200):
        arm.step(q, dq, tau, 1e-3)
    per_call = (time.perf_counter() - start) / 200
    print(f"panda: {per_call * 1e6:.0f} us per 1 ms control period (10 implicitfast steps)")
    assert per_call < 0.05


def test_engine_mujoco_without_mujoco_is_one_line_with_the_extra(tmp_path, monkeypatch, capsys):
    path = tmp_path / "s.toml"
    path.write_text("[plant.actual]\nengine = 'mujoco'\n", encoding="utf-8")
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    code = main(["simulate", "--scenario", str(path)])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.count("\n") == 0 and 'pip install "imdob[physics]"' in err
    # the paper's scenario needs no extra
    assert load_scenario().engine == "imdob"
