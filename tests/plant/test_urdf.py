"""URDF arms on Pinocchio: the paper's arm against TwoLinkArm, a 3-link rig against hand-written
planar kinematics, and every derivative against central finite differences."""

from __future__ import annotations

import pickle
import threading
from pathlib import Path

import numpy as np
import pytest

from imdob.plant.base import Manipulator
from imdob.scenario.model import load_scenario

pytest.importorskip("pinocchio")

from imdob.plant.robots import ROBOTS, load_arm
from imdob.plant.urdf import ArmChanges, Payload, UrdfArm

DATA = Path(__file__).parents[1] / "data"
PAPER = load_scenario()
PLANAR_GRAVITY = (0.0, -PAPER.gravity, 0.0)
RNG = np.random.default_rng(20261215)


def paper_urdf(which: str) -> UrdfArm:
    """The paper's arm from its URDF (x-y plane, gravity -y)."""
    return UrdfArm.from_urdf(DATA / f"paper_arm_{which}.urdf", gravity=PLANAR_GRAVITY)


def states(arm: Manipulator, count: int = 12) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Random ``(q, q', a)`` inside the joint limits (or within +-pi)."""
    limits = arm.position_limits
    lower, upper = limits if limits is not None else (np.full(arm.n, -np.pi), np.full(arm.n, np.pi))
    return [
        (RNG.uniform(lower, upper), RNG.uniform(-2, 2, arm.n), RNG.uniform(-3, 3, arm.n))
        for _ in range(count)
    ]


def close(got: np.ndarray, want: np.ndarray, rel: float) -> None:
    """``got`` equals ``want`` to ``rel`` of ``want``'s largest entry."""
    scale = max(float(np.max(np.abs(want))), 1e-300)
    np.testing.assert_allclose(got, want, rtol=0, atol=rel * scale)


# ----------------------------------------------------------------------- the paper's arm
@pytest.mark.parametrize("which", ["nominal", "actual"])
def test_paper_arm_urdf_equals_two_link_arm(which: str) -> None:
    """M, C, G, N, forward dynamics and both derivatives of the URDF arm are TwoLinkArm's
    formulas (docs/theory.md, section 2, with lc = l/2) to 1e-10 relative; measured ~1e-16."""
    urdf, exact = paper_urdf(which), PAPER.arm(which)
    assert isinstance(urdf, Manipulator)
    assert urdf.n == 2 and urdf.joint_names == ("joint1", "joint2")
    for q, dq, a in states(exact):
        close(urdf.inertia(q), exact.inertia(q), 1e-10)
        close(urdf.coriolis(q, dq), exact.coriolis(q, dq), 1e-10)
        close(urdf.gravity(q), exact.gravity(q), 1e-10)
        close(urdf.bias(q, dq), exact.bias(q, dq), 1e-10)
        close(urdf.acceleration(q, dq, a), exact.acceleration(q, dq, a), 1e-10)
        close(urdf.inertia_jacobian(q, a), exact.inertia_jacobian(q, a), 1e-10)
        for got, want in zip(urdf.bias_jacobian(q, dq), exact.bias_jacobian(q, dq), strict=True):
            close(got, want, 1e-10)


def test_two_link_protocol_additions() -> None:
    """TwoLinkArm states no limits; its d(M a)/dq is (dM/dq2) a in column 2."""
    arm = PAPER.arm("actual")
    assert arm.effort is None and arm.position_limits is None
    q, a = np.array([0.3, -1.1]), np.array([0.7, 2.0])
    np.testing.assert_array_equal(arm.inertia_jacobian(q, a)[:, 0], 0.0)
    np.testing.assert_allclose(arm.inertia_jacobian(q, a)[:, 1], arm.inertia_derivative(q) @ a)


# ----------------------------------------------------------------------- the 3-link rig
RIG = [(2.0, 0.5), (1.5, 0.4), (0.8, 0.3)]  # (mass, length): typed in from the URDF's comment


def planar_rig(q: np.ndarray, masses: list[float], payload: tuple[float, float] | None = None):
    """Hand-written M and G of tests/data/three_link_planar.urdf (x-z plane, axes +y).

    A rotation about +y turns x towards -z, so link i points along (cos phi_i, -sin phi_i),
    phi_i = q1 + ... + qi; a point r (from joint k) moves with d r/d q_k = (r_z, -r_x). Link i
    is a rod: centre of mass at l/2, inertia about y m l^2 / 12 (the URDF's masses are scaled by
    ``masses``, inertias with them). ``payload = (mass, iyy)`` is a body at the tool point.
    """
    phi = np.cumsum(q)
    joints = [np.zeros(2)]
    for (_, length), p in zip(RIG, phi, strict=True):
        joints.append(joints[-1] + length * np.array([np.cos(p), -np.sin(p)]))
    bodies = [
        (m, (joints[i] + joints[i + 1]) / 2, m * RIG[i][1] ** 2 / 12, i)
        for i, m in enumerate(masses)
    ]
    if payload is not None:
        bodies.append((payload[0], joints[3], payload[1], 2))
    M, G = np.zeros((3, 3)), np.zeros(3)
    for m, c, iyy, link in bodies:
        J = np.zeros((2, 3))
        for k in range(link + 1):
            r = c - joints[k]
            J[:, k] = (r[1], -r[0])
        w = (np.arange(3) <= link).astype(float)
        M += m * J.T @ J + iyy * np.outer(w, w)
        G += m * 9.81 * J[1]  # P = m g z: G = dP/dq
    return M, G


def test_three_link_rig_against_hand_kinematics() -> None:
    """Default gravity -z acts in the rig's x-z plane: M and G as the hand formulas say; a 1 kg
    payload on the tool link and a mass scale change them as the hand formulas say; rotor
    inertias add to the diagonal. Measured ~1e-15 relative."""
    arm = UrdfArm.from_urdf(DATA / "three_link_planar.urdf")
    assert arm.gravity_vector == (0.0, 0.0, -9.81)
    changed = UrdfArm.from_urdf(
        DATA / "three_link_planar.urdf",
        changes=ArmChanges(
            payloads=(Payload(1.0, "tool", inertia=(1e-3, 0, 0, 2e-3, 0, 2e-3)),),
            mass_scale={"link2": 1.25},
            armature=(0.1, 0.05, 0.02),
        ),
    )
    masses = [m for m, _ in RIG]
    scaled = [masses[0], 1.25 * masses[1], masses[2]]
    assert changed.total_mass == pytest.approx(sum(scaled) + 1.0, rel=1e-15)
    for q, dq, a in states(arm):
        M, G = planar_rig(q, masses)
        close(arm.inertia(q), M, 1e-10)
        close(arm.gravity(q), G, 1e-10)
        M, G = planar_rig(q, scaled, payload=(1.0, 2e-3))
        close(changed.inertia(q), M + np.diag([0.1, 0.05, 0.02]), 1e-10)
        close(changed.gravity(q), G, 1e-10)
        tau = changed.inertia(q) @ a + changed.bias(q, dq)
        close(changed.acceleration(q, dq, tau), a, 1e-10)


# ----------------------------------------------------------------------- any arm
def _arms() -> dict[str, UrdfArm]:
    flange = ROBOTS["panda"].flange
    heavy = ArmChanges(
        payloads=(
            Payload(1.0, flange, com=(0.01, -0.02, 0.05), inertia=(2e-3, 1e-4, 0, 3e-3, 0, 4e-3)),
        ),
        mass_scale={"panda_link3": 0.9},
        armature=(0.3, 0.3, 0.3, 0.3, 0.1, 0.1, 0.1),
    )
    return {
        "rig": UrdfArm.from_urdf(DATA / "three_link_planar.urdf"),
        "panda+payload": load_arm("panda", changes=heavy),
        "ur5": load_arm("ur5"),
    }


ARMS = _arms()


@pytest.fixture(params=sorted(ARMS))
def arm(request: pytest.FixtureRequest) -> UrdfArm:
    return ARMS[request.param]


def _central(f, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    columns = []
    for k in range(x.size):
        step = np.zeros_like(x)
        step[k] = h
        columns.append((f(x + step) - f(x - step)) / (2 * h))
    return np.array(columns).T


def test_derivatives_against_finite_differences(arm: UrdfArm) -> None:
    """d(M a)/dq, dN/dq, dN/dq' against central differences (h = 1e-6: error ~h^2 + eps/h,
    1e-9 of the entries' scale; asserted 1e-7)."""
    for q, dq, a in states(arm, 6):
        close(arm.inertia_jacobian(q, a), _central(lambda x, a=a: arm.inertia(x) @ a, q), 1e-7)
        dn_dq, dn_ddq = arm.bias_jacobian(q, dq)
        close(dn_dq, _central(lambda x, dq=dq: arm.bias(x, dq), q), 1e-7)
        close(dn_ddq, _central(lambda x, q=q: arm.bias(q, x), dq), 1e-7)


def test_acceleration_jacobian(arm: UrdfArm) -> None:
    """computeABADerivatives' d q''/dq, d q''/dq' against central differences of aba (as
    above: asserted 1e-7 of the entries' scale) and its M^-1 against the inverse of crba's M
    (1e-10), payload, mass scale and armature included."""
    for q, dq, a in states(arm, 6):
        tau = arm.inertia(q) @ a + arm.bias(q, dq)
        da_dq, da_ddq, M_inv = arm.acceleration_jacobian(q, dq, tau)
        close(da_dq, _central(lambda x, dq=dq, tau=tau: arm.acceleration(x, dq, tau), q), 1e-7)
        close(da_ddq, _central(lambda x, q=q, tau=tau: arm.acceleration(q, x, tau), dq), 1e-7)
        close(M_inv, np.linalg.inv(arm.inertia(q)), 1e-10)


def test_lagrangian_identities(arm: UrdfArm) -> None:
    """Independent of how Pinocchio computes each quantity: M symmetric positive definite;
    C q' = M' q' - 1/2 d(q'^T M q')/dq with M' a = d(M a)/dq q'; M' - 2 C skew-symmetric; G the
    gradient of the potential energy; tau = M q'' + N inverts the forward dynamics."""
    for q, dq, a in states(arm, 6):
        M = arm.inertia(q)
        np.testing.assert_array_equal(M, M.T)
        assert np.all(np.linalg.eigvalsh(M) > 0)
        D = arm.inertia_jacobian(q, dq)  # d(M q')/dq
        M_dot = np.column_stack([arm.inertia_jacobian(q, e) @ dq for e in np.eye(arm.n)])
        close(arm.bias(q, dq) - arm.gravity(q), D @ dq - 0.5 * D.T @ dq, 1e-10)
        close(arm.coriolis(q, dq) @ dq, D @ dq - 0.5 * D.T @ dq, 1e-10)
        S = M_dot - 2 * arm.coriolis(q, dq)
        assert np.max(np.abs(S + S.T)) <= 1e-10 * max(1.0, float(np.max(np.abs(S))))
        close(
            arm.gravity(q), _central(lambda x: np.atleast_1d(arm.potential_energy(x)), q)[0], 1e-7
        )
        tau = M @ a + arm.bias(q, dq)
        close(arm.acceleration(q, dq, tau), a, 1e-9)


def test_returned_arrays_are_copies(arm: UrdfArm) -> None:
    """Pinocchio's derivative functions return views into ``data``: the arm copies them; the
    other bindings return new arrays, not copied again. Either way every earlier result
    survives later calls, editing a result changes nothing, and ``M`` is exactly symmetric."""
    (q, dq, a), (q2, dq2, a2) = states(arm, 2)
    calls = {
        "bias_jacobian": lambda q, dq, a: arm.bias_jacobian(q, dq),
        "inertia_jacobian": lambda q, dq, a: (arm.inertia_jacobian(q, a),),
        "inertia": lambda q, dq, a: (arm.inertia(q),),
        "coriolis": lambda q, dq, a: (arm.coriolis(q, dq),),
        "gravity": lambda q, dq, a: (arm.gravity(q),),
        "bias": lambda q, dq, a: (arm.bias(q, dq),),
        "acceleration": lambda q, dq, a: (arm.acceleration(q, dq, a),),
        "acceleration_jacobian": lambda q, dq, a: arm.acceleration_jacobian(q, dq, a),
    }
    first = {name: call(q, dq, a) for name, call in calls.items()}
    saved = {name: [x.copy() for x in arrays] for name, arrays in first.items()}
    for call in calls.values():
        call(q2, dq2, a2)
    for name, arrays in first.items():
        for x, kept in zip(arrays, saved[name], strict=True):
            np.testing.assert_array_equal(x, kept, err_msg=name)
    M = arm.inertia(q)
    np.testing.assert_array_equal(M, M.T)
    M[:] = 0.0
    assert np.all(np.diag(arm.inertia(q)) > 0)
    limits = arm.position_limits
    limits[0][:] = 0.0
    assert not np.array_equal(arm.position_limits[0], limits[0])


def test_threads_and_pickling(arm: UrdfArm) -> None:
    """Each thread computes in its own Pinocchio data; a pickled arm is the same arm."""
    (q, dq, _), (q2, dq2, _) = states(arm, 2)
    want = arm.bias_jacobian(q, dq)[0]
    results: list[bool] = []

    def worker() -> None:
        for _ in range(200):
            results.append(bool(np.array_equal(arm.bias_jacobian(q, dq)[0], want)))

    threads = [threading.Thread(target=worker) for _ in range(2)]
    for thread in threads:
        thread.start()
    for _ in range(200):
        arm.bias_jacobian(q2, dq2)
    for thread in threads:
        thread.join()
    assert all(results) and len(results) == 400
    clone = pickle.loads(pickle.dumps(arm))
    np.testing.assert_array_equal(clone.inertia(q), arm.inertia(q))
    assert clone.joint_names == arm.joint_names


# ----------------------------------------------------------------------- built-in robots
def test_panda_is_reduced_to_seven_arm_joints() -> None:
    """Fingers locked: 7 joints, the URDF's limits and effort; every moving link's mass (hand and
    fingers merged into link 7) is there, and a 1 kg payload adds 1 kg."""
    panda = load_arm("panda")
    assert panda.n == 7
    assert panda.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    np.testing.assert_array_equal(panda.effort, [87, 87, 87, 87, 12, 12, 12])
    lower, upper = panda.position_limits
    np.testing.assert_array_equal(lower[[1, 3, 5]], [-1.7628, -3.0718, -0.0175])
    np.testing.assert_array_equal(upper[[1, 3, 5]], [1.7628, -0.0698, 3.7525])
    links = [4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522]
    assert panda.total_mass == pytest.approx(sum(links) + 0.73 + 2 * 0.015, rel=1e-14)
    heavy = load_arm("panda", changes=ArmChanges(payloads=(Payload(1.0, "panda_link8"),)))
    assert heavy.total_mass == pytest.approx(panda.total_mass + 1.0, rel=1e-14)
    home = np.array(ROBOTS["panda"].home)
    assert np.all((lower < home) & (home < upper))


def test_ur5() -> None:
    """UR5: 6 joints, effort 150/28 N m, home inside the limits."""
    ur5 = load_arm("ur5")
    assert ur5.n == 6 and ur5.name == "ur5"
    np.testing.assert_array_equal(ur5.effort, [150, 150, 150, 28, 28, 28])
    lower, upper = ur5.position_limits
    home = np.array(ROBOTS["ur5"].home)
    assert np.all((lower < home) & (home < upper))


def test_user_file_by_path() -> None:
    """A path loads the file (``load_arm`` tells names from paths)."""
    arm = load_arm(DATA / "three_link_planar.urdf")
    assert arm.name == "three_link_planar" and arm.n == 3
    assert load_arm(str(DATA / "paper_arm_nominal.urdf"), gravity=PLANAR_GRAVITY).n == 2
