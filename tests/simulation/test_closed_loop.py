"""The fused closed loop (the 2-link fast path) against the paper's laws written in the test
(paper_laws.py), its analytic Jacobian, its limits and the observers it refuses."""

from __future__ import annotations

import numpy as np
import pytest
from paper_laws import paper_rhs, scenario_law

from imdob.errors import InputError
from imdob.plant.two_link import TwoLinkArm
from imdob.scenario.model import load_scenario, signals_at
from imdob.simulation.closed_loop import FAST_PATHS, DivergenceError, FusedClosedLoop, RunLimits

PAPER = load_scenario()
CASES = [
    ("ct", "scaled", 0.001, "actual"),
    ("ct", "scaled", 0.001, "nominal"),
    ("proposed", "scaled", 0.001, "actual"),
    ("proposed", "scaled", 0.1, "actual"),
    ("proposed", "paper", 0.3, "actual"),
    ("chen", "scaled", 0.001, "actual"),
]


def _loop(kind: str, realization: str, sigma: float, plant: str):
    scenario = PAPER.replace_observer("proposed", sigma=sigma)
    law = scenario_law(scenario, kind, realization)
    observer = None if kind == "ct" else scenario.observer(kind)
    if kind == "proposed":
        observer = observer.replace(realization=realization)
    arm = scenario.arm(plant)  # type: ignore[arg-type]
    disturbance = scenario.disturbance if plant == "actual" else None
    fused = FusedClosedLoop(
        arm,
        observer,
        scenario.arm("nominal"),
        scenario.kp,
        scenario.kd,
        scenario.reference,
        disturbance,
    )
    plain = paper_rhs(arm, law, scenario.reference, disturbance)
    return scenario, law, fused, plain


def _physical_derivative_in_error_coordinates(kind, law, t, fx, reference):
    """Map (q', q'', x_c') of the plain right-hand side to d/dt of the error coordinates."""
    _, dqd, ddqd = (signals_at(reference, t, k) for k in range(3))
    head = [dqd - fx[0:2], ddqd - fx[2:4]]
    if kind == "proposed":
        head += [ddqd - fx[4:6], fx[6:]]
    elif kind == "chen":
        head += [fx[4:6] + law.X @ ddqd]
    return np.concatenate(head)


@pytest.mark.parametrize(("kind", "realization", "sigma", "plant"), CASES)
def test_fused_right_hand_side_equals_the_paper_laws(kind, realization, sigma, plant):
    """Same torque law, same plant: f_fused(y(x)) = dy/dx f_plain(x) to rounding, f_plain the
    paper's equations in (q, q', x_c) (paper_laws.py).

    Compared block by block (e1', e2', controller, filter rates), each to 1e-12 of its own
    largest entry: the blocks differ in size by up to 1e9 (the filter rows carry 1/sigma), so
    one global scale would hide errors in the slow rows. Measured <= 20 eps per block."""
    scenario, law, fused, plain = _loop(kind, realization, sigma, plant)
    rng = np.random.default_rng(3)
    for t in (0.0, 1.3, 7.9):
        x = rng.standard_normal(4 + law.n_states) * 0.5
        y = fused.to_error_coordinates(t, x[:2], x[2:4], x[4:])
        expected = _physical_derivative_in_error_coordinates(
            kind, law, t, plain(t, x), scenario.reference
        )
        got = fused.rhs(t, y)
        for block in (slice(0, 2), slice(2, 4), slice(4, 6), slice(6, None)):
            if expected[block].size:
                atol = 1e-12 * np.abs(expected[block]).max()
                np.testing.assert_allclose(got[block], expected[block], rtol=1e-12, atol=atol)
        # The recorded outputs use the same code on arrays.
        out = fused.from_error_coordinates(np.array([t]), y[:, None])
        ref = tuple(signals_at(scenario.reference, t, k) for k in range(3))
        np.testing.assert_allclose(out["tau"][:, 0], law.torque(x[:2], x[2:4], x[4:], ref))
        np.testing.assert_allclose(out["q"][:, 0], x[:2], atol=1e-15)


@pytest.mark.parametrize(("kind", "realization", "sigma", "plant"), CASES)
def test_analytic_jacobian_matches_central_differences(kind, realization, sigma, plant):
    """Central differences with h = 1e-6 |y| have error ~h^2 f''' + eps f / h: 1e-7 relative."""
    _, _, fused, _ = _loop(kind, realization, sigma, plant)
    rng = np.random.default_rng(11)
    y = rng.standard_normal(fused.n_states) * 0.3
    J = fused.jacobian(2.1, y)
    fd = np.empty_like(J)
    for i in range(y.size):
        h = 1e-6 * max(1.0, abs(y[i]))
        step = np.zeros_like(y)
        step[i] = h
        fd[:, i] = (fused.rhs(2.1, y + step) - fused.rhs(2.1, y - step)) / (2 * h)
    scale = np.abs(J).max(axis=1, keepdims=True)
    np.testing.assert_allclose(J / scale, fd / scale, atol=1e-7)


def test_initial_state_is_the_papers() -> None:
    _, _, fused, _ = _loop("proposed", "scaled", 0.001, "actual")
    y0 = fused.initial_state(np.array(PAPER.q0), np.array(PAPER.dq0))
    e1 = signals_at(PAPER.reference, 0.0) - PAPER.q0
    e2 = signals_at(PAPER.reference, 0.0, 1) - PAPER.dq0
    np.testing.assert_allclose(y0[:4], np.concatenate([e1, e2]), atol=1e-15)
    np.testing.assert_allclose(y0[4:6], e2, atol=1e-15)  # zeta(0) = q'(0)
    np.testing.assert_array_equal(y0[6:], 0.0)


def test_limits_and_model_type() -> None:
    fused = _loop("ct", "scaled", 0.001, "actual")[2]
    fused.rhs(0.0, np.array([12.5, -12.5, 50.0, -50.0]))  # inside every limit
    with pytest.raises(DivergenceError, match=r"\|qd2 - q2\| exceeded 12\.57 rad \(2 turns\)"):
        fused.rhs(0.0, np.array([0.0, 12.6, 0.0, 0.0]))
    with pytest.raises(DivergenceError, match=r"\|qd1' - q1'\| exceeded 1000 rad/s"):
        fused.rhs(0.0, np.array([0.0, 0.0, 1001.0, 0.0]))
    with pytest.raises(DivergenceError, match=r"\|qd1 - q1\| is not finite"):
        fused.rhs(0.0, np.array([np.nan, 0.0, 0.0, 0.0]))
    nominal, gains = PAPER.arm("nominal"), (PAPER.kp, PAPER.kd)
    strict = FusedClosedLoop(
        PAPER.arm("actual"), None, nominal, *gains, PAPER.reference, limits=RunLimits(torque=1)
    )
    with pytest.raises(DivergenceError, match=r"\|tau1\| exceeded 1 N m"):
        strict.rhs(0.0, np.zeros(4))
    with pytest.raises(InputError, match="TwoLinkArm"):
        FusedClosedLoop(object(), None, nominal, *gains, PAPER.reference)  # type: ignore[arg-type]


def test_fast_paths_and_what_the_fused_loop_refuses() -> None:
    """The registered 2-link fast paths are this loop's; an object that is not a registered
    observer, or a registered one it has no path for, is refused with one line (never run as
    computed torque)."""
    assert {key: FAST_PATHS[key] for key in FAST_PATHS} == {
        (TwoLinkArm, name): FusedClosedLoop for name in (None, "proposed", "chen")
    }
    args = (PAPER.arm("nominal"), PAPER.kp, PAPER.kd, PAPER.reference)
    with pytest.raises(InputError, match="observer must be an instance of a registered") as info:
        FusedClosedLoop(PAPER.arm("actual"), "chen", *args)  # type: ignore[arg-type]
    assert "\n" not in str(info.value)


def test_first_violation_over_samples() -> None:
    """The first sample out of bounds, and in it the first quantity: angle, rate, torque."""
    limits = RunLimits(angle_error=1.0, rate_error=2.0, torque=3.0)
    e = np.array([[0.0, 0.5, 0.5, 2.0], [0.0, 0.0, 0.0, 0.0]])
    de = np.array([[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 2.5, 0.0]])
    tau = np.array([[0.0, 0.0, 4.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    assert limits.first_violation(e, de, tau) == (2, "|qd2' - q2'| exceeded 2 rad/s")
    assert limits.first_violation(e[:, :2], de[:, :2], tau[:, :2]) is None
    assert limits.violation([0.0, 0.0], [0.0, 0.0], [0.0, -3.5]) == "|tau2| exceeded 3 N m"
    assert limits.to_dict() == {"angle_error": 1.0, "rate_error": 2.0, "torque": 3.0}
