"""The 2-link arm of Section V (eq. 1): structure of M, C, G and energy conservation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from imdob.errors import InputError
from imdob.plant.base import Manipulator
from imdob.plant.two_link import TwoLinkArm
from imdob.scenario.model import load_scenario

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
    """Table I with lc = l/2: d1 = m1 lc1^2 + m2 l1^2 + Ic1, d3 = m2 lc2^2 + Ic2, h = m2 l1 lc2,
    g1 = (m1 lc1 + m2 l1) g cos q1, g2 = m2 lc2 g cos(q1 + q2). Table I typed in here, not read
    from the scenario (pytest.approx's default rel = 1e-6: a few roundings of O(1) numbers)."""
    arm = ARMS["nominal-consistent"]
    assert arm.d1 == pytest.approx(3 * 0.375**2 + 2 * 0.75**2 + 0.5625)
    assert arm.d3 == pytest.approx(2 * 0.375**2 + 0.375)
    assert arm.h == pytest.approx(2 * 0.75 * 0.375)
    assert arm.k1 == pytest.approx((3 * 0.375 + 2 * 0.75) * 9.81)
    assert arm.k2 == pytest.approx(2 * 0.375 * 9.81)
    actual = ARMS["actual-consistent"]
    assert actual.d1 == pytest.approx(3.3 * 0.3425**2 + 1.85 * 0.685**2 + 0.516)
    assert actual.d3 == pytest.approx(1.85 * 0.4**2 + 0.3947)
    assert actual.k1 == pytest.approx((3.3 * 0.3425 + 1.85 * 0.685) * 9.81)
    assert actual.k2 == pytest.approx(1.85 * 0.4 * 9.81)
    literal = ARMS["nominal-literal"]
    assert literal.d1 == pytest.approx(3 * 0.375**2 + 2 * (0.75 + 0.375) ** 2 + 0.5625)


def test_matrices_are_the_papers_formulas(arm: TwoLinkArm) -> None:
    """M, C, G entry by entry as docs/theory.md writes them (section 2, Section V), with d1, d3, h
    from Table I."""
    p = arm.links
    d1 = p.m1 * p.lc1**2 + p.I1 + p.m2 * p.l1**2
    if arm.inertia_model == "literal":
        d1 += p.m2 * (p.lc2**2 + 2 * p.l1 * p.lc2)
    d3, h = p.m2 * p.lc2**2 + p.I2, p.m2 * p.l1 * p.lc2
    for q, dq in STATES:
        d2 = h * np.cos(q[1])
        c1, c2 = h * dq[1] * np.sin(q[1]), h * dq[0] * np.sin(q[1])
        g1 = (p.m1 * p.lc1 + p.m2 * p.l1) * arm.g * np.cos(q[0])
        g2 = p.m2 * p.lc2 * arm.g * np.cos(q[0] + q[1])
        # same formulas, differently rounded: a few ulp of entries of size <= 33
        tol = {"rtol": 1e-13, "atol": 1e-13}
        np.testing.assert_allclose(
            arm.inertia(q), [[d1 + 2 * d2 + d3, d2 + d3], [d2 + d3, d3]], **tol
        )
        np.testing.assert_allclose(arm.coriolis(q, dq), [[-c1, -c1 - c2], [c2, 0.0]], **tol)
        np.testing.assert_allclose(arm.gravity(q), [g1 + g2, g2], **tol)


def _lagrangian_dynamics(p, g: float):
    """M(q), N(q, q') = C q' + G and G of the planar arm from its Lagrangian, in SymPy.

    Independent of imdob's formulas: centres of mass at lc1 along link 1 and at l1 + lc2 along
    link 2, angles from the horizontal (gravity along -y), inertias about the centres of mass;
    then M = d^2 T / dq'^2 and Euler-Lagrange d/dt dT/dq' - dT/dq + dV/dq = tau.
    """
    q1, q2, w1, w2 = sp.symbols("q1 q2 w1 w2", real=True)
    q, w = sp.Matrix([q1, q2]), sp.Matrix([w1, w2])
    c1 = sp.Matrix([p.lc1 * sp.cos(q1), p.lc1 * sp.sin(q1)])
    c2 = sp.Matrix(
        [p.l1 * sp.cos(q1) + p.lc2 * sp.cos(q1 + q2), p.l1 * sp.sin(q1) + p.lc2 * sp.sin(q1 + q2)]
    )
    v1, v2 = c1.jacobian(q) * w, c2.jacobian(q) * w
    T = (p.m1 * v1.dot(v1) + p.I1 * w1**2 + p.m2 * v2.dot(v2) + p.I2 * (w1 + w2) ** 2) / 2
    V = g * (p.m1 * c1[1] + p.m2 * c2[1])
    M = sp.hessian(T, (w1, w2))
    G = sp.Matrix([V]).jacobian(q).T
    N = (M * w).jacobian(q) * w - sp.Matrix([T]).jacobian(q).T + G  # d/dt(M) q' - dT/dq + G
    return (sp.lambdify((q1, q2, w1, w2), x, "numpy") for x in (M, N, G))


@pytest.mark.parametrize("which", ["nominal-consistent", "actual-consistent"])
def test_consistent_model_is_the_lagrangian_of_the_arm(which: str) -> None:
    """The default d1 reading (docs/theory.md, section 11) is the rigid two-link arm: M, C q' + G
    and G
    agree with the Euler-Lagrange equations derived symbolically here. Tolerance: the same
    quantities summed in another order, entries <= 33 in size, so a few ulp (measured 9e-16)."""
    arm = ARMS[which]
    M, N, G = _lagrangian_dynamics(arm.links, arm.g)
    for q, dq in STATES:
        np.testing.assert_allclose(arm.inertia(q), M(*q, *dq), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(arm.bias(q, dq), N(*q, *dq).ravel(), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(arm.gravity(q), G(*q, *dq).ravel(), rtol=1e-13, atol=1e-13)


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
    """Central differences, h = 1e-6: truncation h^2 |M'''| / 6 ~ 1e-13, rounding eps |M| / h ~
    1e-9 (|M| <= 5.3), so 1e-8 absolute is 10x above the error bound."""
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
    """Central differences, h = 1e-6: rounding eps |P| / h ~ 1e-9 (|P| <= 30), truncation
    h^2 |P'''| / 6 ~ 1e-11; 1e-7 absolute leaves 100x."""
    h = 1e-6
    for q, _ in STATES:
        grad = [
            (arm.potential_energy(q + h * e) - arm.potential_energy(q - h * e)) / (2 * h)
            for e in np.eye(2)
        ]
        np.testing.assert_allclose(arm.gravity(q), grad, atol=1e-7)


def test_bias_jacobian_matches_finite_differences(arm: TwoLinkArm) -> None:
    """Central differences, h = 1e-6: rounding eps |N| / h ~ 1e-8 (|N| <= 33 at |q'| <= 3),
    truncation ~ h^2 |N'''| ~ 1e-11; 1e-6 absolute leaves 100x."""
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
    arm = PAPER.arm("actual")
    assert arm.links == PAPER.actual
    with pytest.raises(InputError, match="which"):
        PAPER.arm("other")  # type: ignore[arg-type]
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
