"""The 2-link arm of Section V (eq. 1): structure of M, C, G and energy conservation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from imdob.errors import InputError
from imdob.manipulator import Manipulator, TwoLinkArm
from imdob.scenario import load_scenario

PAPER = load_scenario()
ARMS = {
    f"{which}-{model}": TwoLinkArm(getattr(PAPER, which), PAPER.gravity, model)
    for which in ("nominal", "actual")
    for model in ("consistent", "literal")
}
RNG = np.random.default_rng(20240607)
STATES = [(RNG.uniform(-np.pi, np.pi, 2), RNG.uniform(-3, 3, 2)) for _ in range(25)]


@pytest.fixture(params=sorted(ARMS))
def arm(request: pytest.FixtureRequest) -> TwoLinkArm:
    return ARMS[request.param]


def test_is_a_manipulator(arm: TwoLinkArm) -> None:
    assert isinstance(arm, Manipulator)
    assert arm.n == 2


def test_paper_numbers() -> None:
    """Table I with lc = l/2: d1 = m1 lc1^2 + m2 l1^2 + Ic1, d3 = m2 lc2^2 + Ic2, h = m2 l1 lc2."""
    arm = ARMS["nominal-consistent"]
    assert arm.d1 == pytest.approx(3 * 0.375**2 + 2 * 0.75**2 + 0.5625)
    assert arm.d3 == pytest.approx(2 * 0.375**2 + 0.375)
    assert arm.h == pytest.approx(2 * 0.75 * 0.375)
    literal = ARMS["nominal-literal"]
    assert literal.d1 == pytest.approx(3 * 0.375**2 + 2 * (0.75 + 0.375) ** 2 + 0.5625)


def test_inertia_symmetric_positive_definite(arm: TwoLinkArm) -> None:
    """M(q) = M(q)^T > 0 over a dense grid of q2 (M does not depend on q1)."""
    q2 = np.linspace(-np.pi, np.pi, 721)
    M = arm.inertia_q2(q2)
    np.testing.assert_array_equal(M, np.swapaxes(M, -1, -2))
    assert np.linalg.eigvalsh(M).min() > 0
    for q, _ in STATES:
        np.testing.assert_allclose(arm.inertia(q), arm.inertia_q2(q[1]), rtol=0, atol=1e-15)
        shifted = q + np.array([1.3, 0.0])  # M does not depend on q1
        np.testing.assert_allclose(arm.inertia(q), arm.inertia(shifted), atol=1e-15)


def test_inertia_derivative_matches_finite_differences(arm: TwoLinkArm) -> None:
    h = 1e-6
    for q, _ in STATES:
        e2 = np.array([0.0, h])
        fd = (arm.inertia(q + e2) - arm.inertia(q - e2)) / (2 * h)
        np.testing.assert_allclose(arm.inertia_derivative(q), fd, atol=1e-8)


def test_skew_symmetry_of_mdot_minus_2c(arm: TwoLinkArm) -> None:
    """M' - 2C is skew-symmetric, with M' = dM(q + s q')/ds at s = 0 by central differences."""
    h = 1e-6
    for q, dq in STATES:
        m_dot = (arm.inertia(q + h * dq) - arm.inertia(q - h * dq)) / (2 * h)
        S = m_dot - 2 * arm.coriolis(q, dq)
        np.testing.assert_allclose(S + S.T, 0.0, atol=1e-7 * (1 + np.abs(dq).max()))
        assert np.abs(S).max() > 0 or np.allclose(dq, 0)


def test_gravity_is_gradient_of_potential(arm: TwoLinkArm) -> None:
    h = 1e-6
    for q, _ in STATES:
        grad = [
            (arm.potential_energy(q + h * e) - arm.potential_energy(q - h * e)) / (2 * h)
            for e in np.eye(2)
        ]
        np.testing.assert_allclose(arm.gravity(q), grad, atol=1e-7)


def test_bias_jacobian_matches_finite_differences(arm: TwoLinkArm) -> None:
    h = 1e-6
    for q, dq in STATES:
        dn_dq, dn_ddq = arm.bias_jacobian(q, dq)
        for i, e in enumerate(np.eye(2)):
            fd_q = (arm.bias(q + h * e, dq) - arm.bias(q - h * e, dq)) / (2 * h)
            fd_dq = (arm.bias(q, dq + h * e) - arm.bias(q, dq - h * e)) / (2 * h)
            np.testing.assert_allclose(dn_dq[:, i], fd_q, atol=1e-6)
            np.testing.assert_allclose(dn_ddq[:, i], fd_dq, atol=1e-6)


def _energy_drift(arm: TwoLinkArm, coriolis=None) -> float:
    """Relative drift of q'^T M q' / 2 + P over 5 s of the unforced, undamped arm."""
    coriolis = arm.coriolis if coriolis is None else coriolis

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        q, dq = x[:2], x[2:]
        ddq = np.linalg.solve(arm.inertia(q), -coriolis(q, dq) @ dq - arm.gravity(q))
        return np.concatenate([dq, ddq])

    x0 = np.array([0.3, -1.2, 1.5, -2.0])
    sol = solve_ivp(rhs, (0, 5), x0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    assert sol.success
    energy = [arm.energy(x[:2], x[2:]) for x in sol.sol(np.linspace(0, 5, 201)).T]
    scale = arm.energy(x0[:2], x0[2:]) - arm.potential_energy(np.array([-np.pi / 2, 0.0]))
    return float(np.ptp(energy) / abs(scale))


def test_energy_conserved_without_torque(arm: TwoLinkArm) -> None:
    """E = q'^T M q' / 2 + P is a first integral of M q'' + C q' + G = 0.

    DOP853 at rtol = atol = 1e-12 keeps the local error near 1e-12 per step; the measured drift
    of E relative to its range is ~5e-12, so 1e-8 leaves a margin of 1000 for other platforms
    while a wrong model is caught by orders of magnitude: a Coriolis matrix that breaks the
    skew-symmetry of M' - 2C (C / 2 below; C^T would not, q'^T C q' only sees the symmetric
    part) drifts by 5-50%.
    """
    assert _energy_drift(arm) < 1e-8
    assert _energy_drift(arm, lambda q, dq: 0.5 * arm.coriolis(q, dq)) > 1e-3


def test_from_scenario_and_bad_input() -> None:
    arm = TwoLinkArm.from_scenario(PAPER, "actual")
    assert arm.links == PAPER.actual
    with pytest.raises(InputError, match="which"):
        TwoLinkArm.from_scenario(PAPER, "other")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="inertia_model"):
        TwoLinkArm(PAPER.nominal, 9.81, "other")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="m1 must be > 0"):
        dataclasses.replace(PAPER.nominal, m1=0.0)


def test_forward_dynamics_inverts_equation_1(arm: TwoLinkArm) -> None:
    """acceleration() solves M q'' + N = tau: feeding M a + N back gives a."""
    for q, dq in STATES[:5]:
        a = RNG.standard_normal(2)
        tau = arm.inertia(q) @ a + arm.bias(q, dq)
        np.testing.assert_allclose(arm.acceleration(q, dq, tau), a, atol=1e-12)
