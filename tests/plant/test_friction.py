"""Joint friction, the friction-wrapped arm, the actuator lag and their scenario keys (issue 20)."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from imdob.errors import InputError
from imdob.plant.friction import (
    SMOOTHING_VELOCITY,
    ActuatorLag,
    FrictionArm,
    JointFriction,
    rigid_arm,
)
from imdob.plant.two_link import LinkParameters, TwoLinkArm
from imdob.scenario.model import load_scenario

LINKS = LinkParameters(m1=2.0, m2=1.5, l1=0.5, l2=0.4, I1=0.05, I2=0.03, lc1=0.25, lc2=0.2)
STRIBECK = JointFriction(
    viscous=[0.2, 0.05], coulomb=[1.0, 0.4], stribeck=[1.5, 0.6], stribeck_velocity=0.02
)


# ----------------------------------------------------------------------------- the model
def test_torque_is_viscous_plus_smoothed_coulomb_plus_stribeck():
    dq = np.array([0.03, -0.01])
    s = np.tanh(dq / SMOOTHING_VELOCITY)
    e = np.exp(-((dq / 0.02) ** 2))
    expected = (
        np.array([0.2, 0.05]) * dq
        + (np.array([1.0, 0.4]) + (np.array([1.5, 0.6]) - [1.0, 0.4]) * e) * s
    )
    assert np.allclose(STRIBECK.torque(dq), expected, rtol=1e-15, atol=0)
    # odd in q', zero at rest, at the static level just outside the smoothing
    assert np.array_equal(STRIBECK.torque(-dq), -STRIBECK.torque(dq))
    assert np.array_equal(STRIBECK.torque(np.zeros(2)), np.zeros(2))
    near = STRIBECK.torque(np.full(2, 5 * SMOOTHING_VELOCITY))
    assert np.allclose(near, [1.5, 0.6], rtol=0.02)


@pytest.mark.parametrize("friction", [STRIBECK, JointFriction([0.3, 0.0], [0.0, 2.0])])
def test_jacobian_is_the_derivative_of_the_torque(friction):
    """Central differences on 201 rates, step ``h = 1e-6 v_s``.

    Truncation ``~ (h / v_s)^2 f_c / v_s`` (1e-9 here), rounding ``~ eps |tau_f| / h`` (3e-7
    N m s/rad): ``atol = 1e-5`` beside a slope of up to ``f_c / v_s = 1000``.
    """
    h = 1e-6 * SMOOTHING_VELOCITY
    for v in np.linspace(-0.1, 0.1, 201):
        dq = np.array([v, -0.7 * v])
        J = friction.jacobian(dq)
        numeric = np.array(
            [
                (friction.torque(dq + h * e) - friction.torque(dq - h * e)) / (2 * h)
                for e in np.eye(2)
            ]
        ).T
        assert np.allclose(J, numeric, rtol=1e-6, atol=1e-5)
        assert np.count_nonzero(J - np.diag(np.diag(J))) == 0


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"viscous": [0.1, -0.1], "coulomb": [0, 0]}, "friction.viscous[1] must be >= 0"),
        ({"viscous": [0.1], "coulomb": [0, 0]}, "friction.coulomb must have one entry per joint"),
        (
            {"viscous": [0, 0], "coulomb": [1, 1], "stribeck": [2, 0.5]},
            "friction.stribeck[1] must be >= coulomb[1] (1), got 0.5",
        ),
        ({"viscous": [0], "coulomb": [0], "smoothing_velocity": 0}, "smoothing_velocity must"),
        ({"viscous": 0.1, "coulomb": [0]}, "friction.viscous must be a list of numbers"),
    ],
)
def test_bad_friction_is_one_line_naming_the_key(options, message):
    with pytest.raises(InputError) as e:
        JointFriction(**options)
    assert message in str(e.value) and "\n" not in str(e.value)


# ----------------------------------------------------------------------------- closed forms
def _slider(mass: float):
    """One prismatic joint along x, no gravity: ``M = mass``, ``N = 0`` (Pinocchio)."""
    urdf = pytest.importorskip("imdob.plant.urdf")
    pytest.importorskip("pinocchio")
    text = (
        '<robot name="slider"><link name="base"/><link name="block"><inertial>'
        f'<mass value="{mass}"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" '
        'iyz="0"/></inertial></link><joint name="x" type="prismatic"><parent link="base"/>'
        '<child link="block"/><axis xyz="1 0 0"/>'
        '<limit effort="1" velocity="1" lower="-10" upper="10"/></joint></robot>'
    )
    return urdf.UrdfArm.from_xml(text, gravity=(0.0, 0.0, 0.0))


def _coast(arm: FrictionArm, v0: float, t_end: float):
    """Integrate ``q'' = acceleration(q, q', 0)`` (Radau with the analytic Jacobian)."""

    def f(_t, y):
        return [y[1], arm.acceleration(y[:1], y[1:], np.zeros(1))[0]]

    def jac(_t, y):
        _, dqdd_ddq, _ = arm.acceleration_jacobian(y[:1], y[1:], np.zeros(1))
        return [[0.0, 1.0], [0.0, dqdd_ddq[0, 0]]]

    t = np.linspace(0.0, t_end, 401)
    sol = solve_ivp(f, (0, t_end), [0.0, v0], "Radau", t, jac=jac, rtol=1e-10, atol=1e-13)
    assert sol.success
    return t, sol.y


def test_viscous_friction_decays_like_exp_of_minus_b_t_over_m():
    mass, b, v0 = 2.0, 0.8, 1.5
    arm = FrictionArm(_slider(mass), JointFriction([b], [0.0]))
    t, (x, v) = _coast(arm, v0, 5.0)
    assert np.allclose(v, v0 * np.exp(-b * t / mass), rtol=1e-7, atol=1e-10)
    assert np.allclose(x, v0 * mass / b * (1 - np.exp(-b * t / mass)), rtol=1e-7, atol=1e-10)


def test_coulomb_friction_decelerates_at_f_c_over_m_and_stops():
    """``v = v0 - (f_c/m) t`` until ``t_s = m v0 / f_c``, then rest, to the smoothing.

    While ``|v| >> v_s`` the smoothed force is ``f_c (1 - 2 e^(-2 v/v_s))``; near the stop the
    rate decays with time constant ``m v_s / f_c`` (5e-4 s here) from speeds ``~ v_s``, so the
    stop time is off by a few of those and the distance by ``~ v_s`` times them.
    """
    mass, fc, v0 = 2.0, 4.0, 1.0
    arm = FrictionArm(_slider(mass), JointFriction([0.0], [fc]))
    t_stop = mass * v0 / fc
    tau_s = mass * SMOOTHING_VELOCITY / fc
    t, (x, v) = _coast(arm, v0, 2 * t_stop)
    sliding = t < t_stop - 20 * tau_s
    assert np.allclose(v[sliding], v0 - fc / mass * t[sliding], atol=1e-8)
    assert np.all(np.abs(v[t > t_stop + 20 * tau_s]) < 1e-6 * v0)
    assert x[-1] == pytest.approx(mass * v0**2 / (2 * fc), abs=5 * SMOOTHING_VELOCITY * tau_s)


# ----------------------------------------------------------------------------- the wrapper
def test_friction_arm_adds_tau_f_to_the_bias_and_its_jacobian():
    rigid = TwoLinkArm(LINKS)
    arm = FrictionArm(rigid, STRIBECK)
    rng = np.random.default_rng(4)
    for _ in range(20):
        q, dq, tau = rng.uniform(-2, 2, 2), rng.uniform(-0.05, 0.05, 2), rng.uniform(-5, 5, 2)
        assert np.allclose(arm.bias(q, dq), rigid.bias(q, dq) + STRIBECK.torque(dq))
        a = arm.acceleration(q, dq, tau)
        assert np.allclose(arm.inertia(q) @ a + arm.bias(q, dq), tau, atol=1e-12)
        dn_dq, dn_ddq = arm.bias_jacobian(q, dq)
        r_dq, r_ddq = rigid.bias_jacobian(q, dq)
        assert np.array_equal(dn_dq, r_dq)
        assert np.allclose(dn_ddq, r_ddq + STRIBECK.jacobian(dq))
    # no acceleration_jacobian when the rigid arm has none; other attributes are the rigid arm's
    assert not hasattr(arm, "acceleration_jacobian")
    assert arm.d1 == rigid.d1 and arm.joint_names == rigid.joint_names
    assert rigid_arm(arm) is rigid and rigid_arm(rigid) is rigid
    assert pickle.loads(pickle.dumps(arm)) == arm
    with pytest.raises(InputError, match="have one entry per joint"):
        FrictionArm(rigid, JointFriction([0.1], [0.1]))


def test_friction_arm_acceleration_jacobian_on_pinocchio():
    robots = pytest.importorskip("imdob.plant.robots")
    pytest.importorskip("pinocchio")
    rigid = robots.load_arm("ur5")
    friction = JointFriction([0.1] * 6, [0.5] * 6, smoothing_velocity=0.05)
    arm = FrictionArm(rigid, friction)
    q = np.array([0.1, -1.2, 1.4, -1.5, -1.6, 0.2])
    dq, tau = np.linspace(-0.06, 0.04, 6), np.linspace(-3, 3, 6)
    d_dq, d_ddq, M_inv = arm.acceleration_jacobian(q, dq, tau)
    h = 1e-6
    numeric = np.array(
        [
            (arm.acceleration(q, dq + h * e, tau) - arm.acceleration(q, dq - h * e, tau)) / (2 * h)
            for e in np.eye(6)
        ]
    ).T
    assert np.allclose(d_ddq, numeric, rtol=1e-6, atol=1e-6 * np.abs(numeric).max())
    r_dq, _, r_minv = rigid.acceleration_jacobian(q, dq, tau - friction.torque(dq))
    assert np.array_equal(d_dq, r_dq) and np.array_equal(M_inv, r_minv)
    assert arm.total_mass == rigid.total_mass


# ----------------------------------------------------------------------------- actuator lag
def test_actuator_lag_state_space_and_its_exact_discretization():
    lag = ActuatorLag([0.002, 0.01, 0.05])
    A, B = lag.state_space()
    assert np.array_equal(A, -np.diag([500.0, 100.0, 20.0])) and np.array_equal(B, -A)
    h = 1e-3
    Ad, Bd = lag.discrete(h)
    block = expm(np.block([[A, B], [np.zeros((3, 6))]]) * h)
    assert np.allclose(Ad, block[:3, :3], rtol=1e-13, atol=1e-15)
    assert np.allclose(Bd, block[:3, 3:], rtol=1e-13, atol=1e-15)
    # a unit step held over k periods: 1 - exp(-k h / T_a)
    x = np.zeros(3)
    for _ in range(7):
        x = Ad @ x + Bd @ np.ones(3)
    assert np.allclose(x, 1 - np.exp(-7 * h / np.array(lag.time_constant)), rtol=1e-13)


@pytest.mark.parametrize("values", [[0.01, 0.0], [0.01, -1], [], [0.01, float("nan")]])
def test_bad_time_constants_are_refused(values):
    with pytest.raises(InputError, match=r"plant.actual.actuator.time_constant"):
        ActuatorLag(values)


# ----------------------------------------------------------------------------- scenario keys
def write(tmp_path, text):
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_paper_scenario_has_no_friction_lag_or_engine():
    s = load_scenario()
    assert (s.friction, s.actuator, s.engine) == (None, None, "imdob")
    assert isinstance(s.arm("actual"), TwoLinkArm)
    assert not {"friction", "actuator", "engine"} & set(s.to_dict())


def test_paper_arm_takes_friction_and_actuator_tables(tmp_path):
    s = load_scenario(
        write(
            tmp_path,
            "[plant.actual.friction]\nviscous = [0.1, 0.2]\ncoulomb = [0.5, '1/4']\n"
            "stribeck = [0.6, 0.3]\nsmoothing_velocity = 0.002\n"
            "[plant.actual.actuator]\ntime_constant = [0.002, 0.003]\n",
        )
    )
    assert s.friction == JointFriction(
        [0.1, 0.2], [0.5, 0.25], [0.6, 0.3], smoothing_velocity=0.002
    )
    assert s.actuator == ActuatorLag([0.002, 0.003])
    arm, nominal = s.arm("actual"), s.arm("nominal")
    assert isinstance(arm, FrictionArm) and isinstance(nominal, TwoLinkArm)
    assert arm.rigid == TwoLinkArm(s.actual, s.gravity, s.inertia_model)
    data = json.loads(json.dumps(s.to_dict()))
    assert data["friction"]["coulomb"] == [0.5, 0.25]
    assert data["actuator"] == {"time_constant": [0.002, 0.003]} and "engine" not in data
    # the link keys of [plant.actual] still apply beside the new tables
    assert s.actual == load_scenario().actual


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "[plant.actual.friction]\nviscose = [0, 0]\n",
            "unknown scenario key 'plant.actual.friction.viscose'",
        ),
        (
            "[plant.actual.friction]\ncoulomb = [1]\n",
            "plant.actual.friction.coulomb must be an array of 2 numbers",
        ),
        (
            "[plant.actual.friction]\ncoulomb = [1, 1]\nstribeck = [2, 0.5]\n",
            "plant.actual.friction.stribeck[1] must be >= coulomb[1]",
        ),
        ("[plant.actual.actuator]\n", "plant.actual.actuator.time_constant must be given"),
        (
            "[plant.actual.actuator]\ntime_constant = [0.1, 0]\n",
            "plant.actual.actuator.time_constant[1] must be > 0",
        ),
        (
            "[plant.actual]\nengine = 'bullet'\n",
            "plant.actual.engine must be one of ('imdob', 'mujoco'), got 'bullet'",
        ),
        (
            "[plant]\ninertia_model = 'literal'\n[plant.actual]\nengine = 'mujoco'\n",
            "plant.inertia_model must be 'consistent' for MuJoCo",
        ),
    ],
)
def test_bad_actual_keys_are_one_line(tmp_path, text, message):
    with pytest.raises(InputError) as e:
        load_scenario(write(tmp_path, text))
    assert message in str(e.value) and "\n" not in str(e.value)


def test_robot_friction_defaults_to_the_urdf_dynamics(tmp_path):
    pytest.importorskip("pinocchio")
    pytest.importorskip("example_robot_data")
    base = "[plant]\nrobot = 'panda'\n"
    assert load_scenario(write(tmp_path, base)).friction is None
    s = load_scenario(write(tmp_path, base + "[plant.actual.friction]\n"))
    # the Panda's URDF: <dynamics damping="0.003" friction="0.0"/> on each arm joint
    assert s.friction == JointFriction([0.003] * 7, [0.0] * 7)
    s = load_scenario(
        write(
            tmp_path,
            base + "[plant.actual.friction]\ncoulomb = [0.5, 0.5, 0.5, 0.5, 0.2, 0.2, 0.2]\n",
        )
    )
    assert s.friction.viscous == (0.003,) * 7 and s.friction.coulomb[-1] == 0.2
    assert isinstance(s.arm("actual"), FrictionArm)
    assert hasattr(s.arm("actual"), "acceleration_jacobian")
    with pytest.raises(InputError, match=r"unknown scenario key 'plant\.actual\.friction\.b'"):
        load_scenario(write(tmp_path, base + "[plant.actual.friction]\nb = 1\n"))


def test_robot_template_lists_the_new_keys_and_they_load_uncommented(tmp_path):
    pytest.importorskip("pinocchio")
    pytest.importorskip("example_robot_data")
    from imdob.scenario.robot import robot_template_text

    lines = []
    for line in robot_template_text("ur5").splitlines():
        table = line.startswith(("# [plant.actual.friction]", "# [plant.actual.actuator]"))
        key = line.startswith(("# viscous =", "# coulomb =", "# time_constant =", "# engine ="))
        if line == "# [plant.actual]" or table or key:
            line = line[2:].split("  #")[0]
        lines.append(line)
    s = load_scenario(write(tmp_path, "\n".join(lines)))
    assert s.friction == JointFriction([0.0] * 6, [0.0] * 6)
    assert s.actuator == ActuatorLag([0.002] * 6) and s.engine == "imdob"
