"""A_psi (eq. 14), uncertainty sets, Hurwitz scan and the common P_psi of condition (15).

Reference SDP values below were produced with cvxpy 1.9.3 + Clarabel 0.11 (SCS when Clarabel
failed) in a throwaway virtual environment, on the matrices these tests build, by

    python -m venv /tmp/sdpref && /tmp/sdpref/bin/pip install cvxpy numpy
    /tmp/sdpref/bin/python refall.py CASE ...   # saved A from A_psi(build_set(...)) as .npz

where refall.py solves, for each stack A (K, N, N),

    trace:  max t  s.t.  -(P A_k + A_k^T P) >= t I,  P >= 0,  tr P = N
    norm:   max t  s.t.  -(P A_k + A_k^T P) >= t I,  0 <= P <= I      (t* = best rho)

with ``cp.Problem(cp.Maximize(t), constraints).solve(solver="CLARABEL")`` and records the
solver status. The repository's tests do not need cvxpy.
"""

from __future__ import annotations

import control
import mpmath
import numpy as np
import pytest
from matplotlib.figure import Figure

import imdob.robust.analysis
import imdob.robust.certificate
import imdob.robust.evp
import imdob.robust.lyapunov
import imdob.robust.scale
import imdob.robust.sets
from imdob.errors import InputError
from imdob.observer.fast_matrix import A_psi
from imdob.observer.filter import InternalModel, alpha_from_poles
from imdob.robust.analysis import hurwitz_scan, robust_analysis, verify_certificate
from imdob.robust.evp import max_margin
from imdob.robust.lyapunov import common_lyapunov, lyapunov
from imdob.robust.scale import admissible_scale
from imdob.robust.sets import box_set, build_set, configuration_set, geodesic, ratio_set
from imdob.scenario.model import load_scenario

PAPER = load_scenario()
ALPHA = PAPER.observer("proposed").internal_model.alpha  # roots of p_alpha all at -1
MU = PAPER.observer("proposed").mu

# --- reference SDP values (Clarabel unless noted; see the module docstring) -------------
#: configuration set, 72 samples, geodesic scale s: (trace t*, status), (norm t*, status)
REF_CONFIGURATION = {
    1.0: ((3.8473264766054454e-04, "optimal"), (3.04638238006342e-05, "optimal_inaccurate")),
    2.0: ((3.7327504713054123e-04, "optimal"), (3.1447225099339605e-05, "optimal_inaccurate")),
    5.0: ((1.345271949853891e-04, "optimal"), (1.1881089248455813e-05, "optimal_inaccurate")),
    # Clarabel: -4.13e-8 "optimal_inaccurate"; we find a certificate (checked here directly).
    7.1875: ((-4.1267314087215306e-08, "optimal_inaccurate"), (-7.3e-10, "optimal_inaccurate")),
    # beyond the admissible scale both sides see t* ~ 0 (weak infeasibility):
    7.25: ((-5.142614117431242e-08, "optimal_inaccurate"), (-8.7e-10, "optimal_inaccurate")),
    8.0: ((-6.6970968302076e-08, "optimal_inaccurate"), (-6.0e-10, "optimal_inaccurate")),
}
#: configuration set, 24 samples, alpha roots at -0.5: Clarabel "optimal" on both.
REF_ALPHA_HALF = (1.2098663737273643e-04, 1.563670329311647e-05)
#: ratio set (m_bar = 1): default band 72 samples; band (0.5, 1.9) 16 samples
REF_RATIO = (6.217884345935592e-03, 1.3413384540732142e-03)  # both "optimal_inaccurate"
REF_RATIO_WIDE = (3.0074674982525897e-05, 3.886640663196567e-06)  # "optimal", "inaccurate"
#: Generic Hurwitz families (``_family`` below), all "optimal": trace t*, norm t* (None if
#: t* <= 0: the norm problem then only gives ~0).
REF_FAMILY = {
    1: (-0.13417504953736095, None),
    2: (1.1918297439498515, 0.5845853952659559),
    3: (1.277825304197903, 0.8855832855378721),
    4: (2.3767924022820344, 1.5867068652736922),
    5: (-0.24093694889640455, None),
    6: (4.730243687098602, 3.418149711966396),
    7: (-0.5053051226370558, None),
    8: (1.1439263081799038, 0.7320023805831709),
}
FAMILY_CASES = {1: (4, 0.3), 2: (4, 1.0), 3: (6, 1.0), 4: (6, 2.0), 5: (8, 0.5), 6: (8, 3.0),
                7: (3, 0.1), 8: (5, 1.5)}  # fmt: skip
# Clarabel *failed* on the 24-sample configuration set with alpha roots at -2 and with
# mu = 500, and SCS returned "optimal" with a P that violates the LMI (its own margin
# -0.023 and -0.31); the search below finds checked certificates for both.


def _family(seed: int, K: int, N: int, shift: float) -> np.ndarray:
    """Deterministic pseudo-random Hurwitz matrices (no RNG: stable across numpy versions)."""
    k, i, j = np.meshgrid(
        np.arange(1, K + 1), np.arange(1, N + 1), np.arange(1, N + 1), indexing="ij"
    )
    X = np.sin(12.9898 * i + 78.233 * j + 37.719 * k + 0.731 * seed) * 43758.5453
    A = 2.0 * (2.0 * (X - np.floor(X)) - 1.0)
    top = np.linalg.eigvals(A).real.max(axis=1)
    return A - (top + shift)[:, None, None] * np.eye(N)


def _configuration_A(samples: int, scale: float = 1.0, alpha=ALPHA, mu=MU) -> np.ndarray:
    u = configuration_set(PAPER, samples, scale=scale)
    return A_psi(u.M, u.M_bar, alpha, mu)


def _margins(P: np.ndarray, A: np.ndarray) -> np.ndarray:
    """lambda_min(-(P A_k + A_k^T P)), computed here without the library."""
    return np.array([np.linalg.eigvalsh(-(P @ a + a.T @ P))[0] for a in A])


# ------------------------------------------------------------------------ A_psi, eq. (14)
@pytest.mark.parametrize(
    ("m", "m_bar", "mu", "poles"),
    [(2.0, 1.0, 3.0, [-1, -1]), (0.7, 1.3, 50.0, [-1] * 7), (4.0, 0.25, 5.0, [-0.5, -2, -3])],
)
def test_a_psi_n1_characteristic_polynomial(m, m_bar, mu, poles):
    """n = 1: det(sI - A_psi) = s^nu (s + mu/m_bar) + (mu/m) p_alpha(s) (Schur complement)."""
    alpha = alpha_from_poles(poles)
    nu = len(alpha)
    A = A_psi([[m]], [[m_bar]], alpha, mu)
    assert A.shape == (nu + 1, nu + 1)
    p_alpha = np.concatenate(([1.0], alpha[::-1]))
    for s in (0.3 + 1.0j, -0.5 + 3.0j, 2.0, 1j * 5.0):
        expected = s**nu * (s + mu / m_bar) + mu / m * np.polyval(p_alpha, s)
        assert np.linalg.det(s * np.eye(nu + 1) - A) == pytest.approx(expected, rel=1e-10)


def _char_poly_n2(M, M_bar, alpha, mu) -> np.ndarray:
    """Coefficients of det(sI - A_psi) for n = 2, from the block structure of eq. (14).

    The Schur complement of s I - I (x) A_nu, with C_nu (sI - A_nu)^-1 alpha^fl = (p_alpha(s) -
    s^nu) / s^nu, gives det(sI - A_psi) = det(s^nu (s I + mu M_bar^-1) + mu M^-1 p_alpha(s)):
    a 2x2 polynomial matrix, expanded here with numpy.polymul (no imdob code).
    """
    nu, Mi, Mbi = len(alpha), np.linalg.inv(M), np.linalg.inv(M_bar)
    p_alpha = np.concatenate(([1.0], np.asarray(alpha, float)[::-1]))
    s_nu = np.eye(1, nu + 1)[0]

    def entry(i, j):
        fast = np.polymul(s_nu, [float(i == j), mu * Mbi[i, j]])  # s^nu (s I + mu M_bar^-1)
        return np.polyadd(fast, mu * Mi[i, j] * p_alpha)

    return np.polysub(np.polymul(entry(0, 0), entry(1, 1)), np.polymul(entry(0, 1), entry(1, 0)))


def _max_real_root(coefficients) -> float:
    """Largest real part of the roots, in 40-digit arithmetic (mpmath.polyroots)."""
    with mpmath.workdps(40):
        roots = mpmath.polyroots([mpmath.mpf(c) for c in coefficients], maxsteps=500, extraprec=300)
        return float(max(mpmath.re(r) for r in roots))


def test_a_psi_n2_characteristic_polynomial():
    """n = 2, non-diagonal M and M_bar: det(sI - A_psi) equals the Schur-complement polynomial.

    |det| is 6e2 to 2e7 at these s; LU determinant and polynomial evaluation agree to <= 3e-15
    relative (measured), so 1e-10 (the n = 1 test's tolerance) is far above rounding while any
    wrong block changes the polynomial at O(1)."""
    rng = np.random.default_rng(5)
    X = rng.standard_normal((2, 2, 2))
    M, M_bar = X[0] @ X[0].T + 0.5 * np.eye(2), X[1] @ X[1].T + 0.8 * np.eye(2)
    alpha, mu = alpha_from_poles([-1, -2, -0.5 + 1j, -0.5 - 1j]), 6.0
    A = A_psi(M, M_bar, alpha, mu)
    poly = _char_poly_n2(M, M_bar, alpha, mu)
    assert len(poly) == A.shape[0] + 1 == 2 * (len(alpha) + 1) + 1
    for s in (0.3 + 1.0j, -0.5 + 3.0j, 2.0, 1j * 5.0):
        det = np.linalg.det(s * np.eye(len(A)) - A)
        assert det == pytest.approx(np.polyval(poly, s), rel=1e-10)


def test_a_psi_blocks_n3_explicit():
    """Kronecker layout of eq. (14) for n = 3, entry by entry from the definition."""
    rng = np.random.default_rng(3)
    X = rng.standard_normal((2, 3, 3))
    M, M_bar = X[0] @ X[0].T + np.eye(3), X[1] @ X[1].T + 2 * np.eye(3)
    alpha = alpha_from_poles([-1, -2, -3, -4])
    nu, mu = 4, 7.0
    A = A_psi(M, M_bar, alpha, mu)
    assert A.shape == (3 * nu + 3, 3 * nu + 3)
    Mi, Mbi = np.linalg.inv(M), np.linalg.inv(M_bar)
    for i in range(3):
        rows = slice(i * nu, (i + 1) * nu)
        for j in range(3):
            block = A[rows, j * nu : (j + 1) * nu]
            assert np.array_equal(block, np.eye(nu, k=1) if i == j else np.zeros((nu, nu)))
            column = A[rows, 3 * nu + j]  # mu (I_n (x) alpha^fl)
            assert np.allclose(column, mu * alpha[::-1] if i == j else 0.0)
            row = A[3 * nu + i, j * nu : (j + 1) * nu]  # -(M^-1 (x) C_nu)
            assert np.allclose(row, -Mi[i, j] * np.eye(1, nu)[0])
    assert np.allclose(A[3 * nu :, 3 * nu :], -mu * (Mi + Mbi))
    stacked = A_psi(np.stack([M, M_bar]), np.stack([M_bar, M]), alpha, mu)
    assert np.allclose(stacked[0], A) and np.allclose(stacked[1], A_psi(M_bar, M, alpha, mu))


@pytest.mark.parametrize("q2", [0.0, 1.1, np.pi])
@pytest.mark.parametrize("sigma", [1e-2, 1e-3])
def test_a_psi_is_the_fast_subsystem_of_the_closed_loop(q2, sigma):
    """Linearise the closed loop (eq. 4, Fig. 1, filter (11) in eta coordinates) for frozen
    q, q' in the stretched time; the Jacobian in (eta, xi) is A_psi up to the O(sigma) terms
    of eq. (24), which vanish as sigma -> 0."""
    arm, model = (
        PAPER.arm("actual"),
        PAPER.arm("nominal"),
    )
    im = InternalModel.design(
        PAPER.observer("proposed").internal_model.disturbance.frequencies, sigma
    )
    F, G, C = im.scaled_matrices()
    n, nu, mu = 2, im.nu, MU
    q, dq = np.array([0.3, q2]), np.array([0.4, -0.2])
    tau_r, tau_d = np.array([1.0, -2.0]), np.array([3.0, 5.0])

    def stretched(x: np.ndarray) -> np.ndarray:
        eta, xi = x[: n * nu].reshape(n, nu), x[n * nu :]
        Mb = model.inertia(q)
        dzeta = -mu * np.linalg.solve(Mb, xi)  # zeta' = -(1/sigma) Lambda (zeta - q')
        tau_hat = Mb @ dzeta + model.bias(q, dq)
        tau = tau_r - tau_hat + eta @ C[0]  # tau = tau_r - (tau_hat - (I (x) C) eta)
        ddq = np.linalg.solve(arm.inertia(q), tau + tau_d - arm.bias(q, dq))
        d_eta = eta @ F.T + np.outer(tau, G[:, 0])  # sigma eta' = F eta + G tau
        return np.concatenate([d_eta.reshape(-1), dzeta - ddq])  # sigma xi' = zeta' - q''

    size = n * (nu + 1)
    x0 = np.linspace(-1.0, 1.0, size)
    J = np.column_stack(
        [(stretched(x0 + e) - stretched(x0 - e)) / 2.0 for e in np.eye(size)]
    )  # the field is affine: central differences are exact up to rounding
    v = sigma ** np.arange(1, nu + 1) * im.disturbance.delta_fl  # Delta_sigma delta^fl
    correction = np.zeros((size, size))
    correction[: n * nu, : n * nu] = np.kron(np.eye(n), np.outer(v, np.eye(1, nu)[0]))
    correction[: n * nu, n * nu :] = mu * np.kron(np.eye(n), v.reshape(nu, 1))
    expected = A_psi(arm.inertia(q), model.inertia(q), im.alpha, mu)
    assert np.allclose(J + correction, expected, rtol=1e-10, atol=1e-9)
    assert np.abs(J - expected).max() <= 2 * mu * 38 * sigma**2  # mu Delta delta, -> 0


# ----------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("call", "words"),
    [
        (lambda: A_psi([[1.0]], [[1.0]], [1.0, -2.0], 1.0), ["alpha", "Hurwitz", "root"]),
        (lambda: A_psi([[1.0]], [[1.0]], [1.0, 2.0], 0.0), ["mu", "> 0", "0.0"]),
        (lambda: A_psi([[1.0]], [[1.0]], [1.0, 2.0], -3.0), ["mu", "> 0", "-3.0"]),
        (lambda: A_psi([[1, 2], [3, 4]], np.eye(2), [1.0], 1.0), ["M ", "symmetric", "[[1.0"]),
        (lambda: A_psi(np.eye(2), -np.eye(2), [1.0], 1.0), ["M_bar", "positive definite"]),
        (lambda: A_psi(np.stack([np.eye(2), -np.eye(2)]), np.stack([np.eye(2)] * 2), [1.0], 1.0),
         ["M[1]", "positive definite"]),
        (lambda: configuration_set(PAPER, 1), ["samples", ">= 2", "1"]),
        (lambda: configuration_set(PAPER, 2.5), ["samples", "integer"]),
        (lambda: build_set("cube", PAPER),
         ["set must be one of", "'configuration', 'box', 'ratio'", "'cube'"]),
        (lambda: ratio_set(PAPER, 8, m_bar=-1.0), ["m_bar", "> 0", "-1.0"]),
        (lambda: ratio_set(PAPER, 8, band=(-1.0, 2.0)), ["ratio", "> 0", "-1.0"]),
        (lambda: robust_analysis(PAPER, "box", samples=1), ["samples", ">= 2"]),
        (lambda: robust_analysis(PAPER, "ratio", mu=-1.0), ["mu", "> 0"]),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_naming_parameter_value_and_rule(call, words):
    with pytest.raises(InputError) as info:
        call()
    message = str(info.value)
    assert "\n" not in message
    for word in words:
        assert word in message


# ------------------------------------------------------------------------ uncertainty sets
def test_configuration_set_covers_q2_by_symmetry():
    u = configuration_set(PAPER, 9)
    assert u.n_samples == 9 and u.where["q2"][0] == 0.0 and u.where["q2"][-1] == np.pi
    arm = PAPER.arm("actual")
    q2 = np.linspace(0, 2 * np.pi, 17)
    assert np.allclose(arm.inertia_q2(q2), arm.inertia_q2(2 * np.pi - q2))  # M(q2) = M(-q2)
    assert np.allclose(arm.inertia(np.array([1.234, 0.5])), arm.inertia_q2(0.5))  # no q1
    assert "q2 in [0, pi]" in u.description and "actual and the nominal arm" in u.description


def test_box_set_extreme_points():
    u = box_set(PAPER, 6)
    assert u.n_samples == 6 * (6 + 2)
    eigs = np.linalg.eigvalsh(np.linalg.inv(u.M))
    m_minus, m_plus = 1 / eigs.max(), 1 / eigs.min()
    arm_eigs = np.linalg.eigvalsh(PAPER.arm("actual").inertia_q2(
        np.linspace(0, np.pi, 1441)))  # fmt: skip
    assert m_minus == pytest.approx(arm_eigs.min()) and m_plus == pytest.approx(arm_eigs.max())
    for e in eigs:  # every M^-1 has eigenvalues in {1/m+, 1/m-}
        assert all(min(abs(x - 1 / m_plus), abs(x - 1 / m_minus)) < 1e-12 for x in e)
    assert len(np.unique(u.M_bar.round(12), axis=0)) == 6  # M_bar varies with q2
    assert "extreme points" in u.description and "m- I <= M <= m+ I" in u.description


def test_box_worst_case_lies_at_extreme_points():
    """lambda_max(P A + A^T P) is convex in M^-1: at an interior M^-1 = R diag(x) R^T it is
    at most its value at the extreme points R diag(a|b, a|b) R^T (the claim behind box_set)."""
    rng = np.random.default_rng(7)
    a, b, M_bar = 0.25, 4.0, np.array([[3.0, 1.0], [1.0, 0.7]])
    N = 2 * (len(ALPHA) + 1)
    X = rng.standard_normal((N, N))
    P = X @ X.T + np.eye(N)

    def f(m_inv: np.ndarray) -> float:
        A = A_psi(np.linalg.inv(m_inv), M_bar, ALPHA, MU)
        return float(np.linalg.eigvalsh(P @ A + A.T @ P)[-1])

    for _ in range(20):
        theta, x = rng.uniform(0, np.pi), rng.uniform(a, b, 2)
        R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
        corners = [R @ np.diag([u, v]) @ R.T for u in (a, b) for v in (a, b)]
        assert f(R @ np.diag(x) @ R.T) <= max(f(c) for c in corners) + 1e-9


def test_geodesic_and_ratio_set():
    u = configuration_set(PAPER, 5)
    assert np.allclose(geodesic(u.M_bar, u.M, 0.0), u.M_bar)
    assert np.allclose(geodesic(u.M_bar, u.M, 1.0), u.M)
    r = np.sort(np.linalg.eigvals(np.linalg.solve(u.M_bar, u.M)).real, axis=1)
    r3 = np.sort(np.linalg.eigvals(np.linalg.solve(u.M_bar, geodesic(u.M_bar, u.M, 3.0))).real)
    assert np.allclose(r3, r**3)  # inertia ratios r -> r^s
    band = ratio_set(PAPER, 5, band=(0.5, 2.0), m_bar=3.0, scale=2.0)
    assert np.allclose(band.where["ratio"], np.geomspace(0.25, 4.0, 5))
    assert np.allclose(band.M[:, 0, 0], 3.0 * band.where["ratio"]) and band.n == 1
    default = ratio_set(PAPER, 3)
    assert default.where["ratio"][0] == pytest.approx(r.min(), rel=1e-3)
    assert default.where["ratio"][-1] == pytest.approx(r.max(), rel=1e-3)


# ---------------------------------------------------------------- Lyapunov and Hurwitz
def test_lyapunov_matches_python_control():
    A = _configuration_A(3)[1]
    P = lyapunov(A)
    assert np.allclose(P @ A + A.T @ P, -np.eye(len(A)), atol=1e-8 * np.abs(P).max())
    assert np.allclose(P, control.lyap(A.T, np.eye(len(A))), rtol=1e-8, atol=1e-10)
    assert np.linalg.eigvalsh(P)[0] > 0  # A Hurwitz <=> P > 0


def test_hurwitz_scan_paper_configuration_and_box():
    """max Re eig(A_psi) per sample against the largest real root of the characteristic
    polynomial (``_char_poly_n2``, 40-digit roots): an independent reference for the module
    docstring's -0.4468 at q2 = pi and +0.64 for the box. The worst roots are simple (a complex
    pair 0.05 from the next root), so eig and polynomial roots agree to ~1e-13 (measured 5e-14);
    1e-9 relative leaves a wide margin and still pins every printed digit."""
    u = configuration_set(PAPER, 73)
    scan = hurwitz_scan(u, ALPHA, MU)
    reference = np.array(
        [_max_real_root(_char_poly_n2(u.M[k], u.M_bar[k], ALPHA, MU)) for k in range(0, 73, 24)]
    )
    np.testing.assert_allclose(scan.max_real[::24], reference, rtol=1e-9)
    assert scan.worst == 72 and scan.where["q2"] == pytest.approx(np.pi)  # the last sample
    assert scan.value == pytest.approx(reference[-1], rel=1e-9)
    assert scan.hurwitz and round(scan.value, 4) == -0.4468  # regression: the docstring value
    bset = box_set(PAPER, 6)
    box = hurwitz_scan(bset, ALPHA, MU)
    assert not box.hurwitz and box.value > 0.5  # M = m+ I against the lightest M_bar
    worst = _max_real_root(_char_poly_n2(bset.M[box.worst], bset.M_bar[box.worst], ALPHA, MU))
    assert box.value == pytest.approx(worst, rel=1e-9)
    assert np.allclose(bset.M[box.worst], bset.M[box.worst][0, 0] * np.eye(2))  # M = m I
    assert box.where["theta"] is None and box.to_dict()["hurwitz"] is False


# ------------------------------------------------------------------- the EVP and search
@pytest.mark.parametrize("a", [0.5, 1.0, 1.9])
def test_analytic_pair_feasible(a):
    """[[-1, a], [0, -1]] and its transpose: P = I gives the best rho, rho* = 2 - a; the
    search's P (the first certificate, in balanced coordinates) is checked here directly and
    its rho lies below rho*, which lies below the certified bound."""
    A = np.array([[[-1.0, a], [0.0, -1.0]], [[-1.0, 0.0], [a, -1.0]]])
    res = common_lyapunov(A)
    assert res.status == "feasible" and res.found and res.proof == "certificate"
    assert np.all(_margins(res.P, A) > 0) and np.linalg.eigvalsh(res.P)[0] > 0
    assert 0 < res.rho <= (2 - a) * (1 + 1e-9) <= res.rho_upper * (1 + 1e-9)
    assert res.rho == pytest.approx(_margins(res.P, A).min(), rel=1e-9)


@pytest.mark.parametrize("a", [2.5, 3.0])
def test_analytic_pair_infeasible_with_dual_certificate(a):
    A = np.array([[[-1.0, a], [0.0, -1.0]], [[-1.0, 0.0], [a, -1.0]]])
    res = common_lyapunov(A)
    assert res.status == "infeasible" and not res.found and res.trace_upper < 0
    assert res.proof == "dual"
    # Z_k = V_k V_k^T >= 0 by construction; sum_k (A_k Z_k + Z_k A_k^T) > 0 proves that no P
    # exists: 0 < tr(P G) = sum_k tr((P A_k + A_k^T P) Z_k) < 0 otherwise. Checked with numpy.
    active = A[list(res.phase1_active)]
    V = res.Z_factor
    G = sum(x @ v @ v.T + v @ v.T @ x.T for x, v in zip(active, V, strict=True))
    assert np.linalg.eigvalsh(G)[0] > 1e-6 * np.abs(G).max()
    assert np.allclose(res.Z, V @ np.swapaxes(V, 1, 2))


@pytest.mark.parametrize("seed", sorted(REF_FAMILY))
def test_generic_family_matches_reference_sdp(seed):
    """The EVP's value equals Clarabel's (trace normalisation); the search's verdict agrees,
    and its rho lies below the reference's best rho, below the certified bound."""
    A = _family(seed, FAMILY_CASES[seed][0], 5, FAMILY_CASES[seed][1])
    trace_ref, norm_ref = REF_FAMILY[seed]
    sol = max_margin(A, tol=1e-6)
    assert sol.lower <= trace_ref + 1e-6 * abs(trace_ref) and trace_ref <= sol.upper + 1e-6
    assert sol.upper - sol.lower <= 1e-5 * abs(trace_ref)
    res = common_lyapunov(A)
    if norm_ref is None:
        assert res.status == "infeasible" and res.trace_upper < 0 and res.proof == "dual"
    else:
        assert res.status == "feasible" and np.all(_margins(res.P, A) > 0)
        assert res.rho <= norm_ref * (1 + 1e-6) <= res.rho_upper * (1 + 1e-6)


def test_paper_configuration_set_against_reference_sdp():
    """72 samples, s = 1: the EVP's value in the original coordinates equals Clarabel's; the
    search (balanced coordinates) certifies, checked here directly."""
    A = _configuration_A(72)
    (trace_ref, _), (norm_ref, _) = REF_CONFIGURATION[1.0]
    sol = max_margin(A, tol=1e-4)
    assert sol.lower == pytest.approx(trace_ref, rel=1e-4)
    assert sol.lower <= trace_ref * (1 + 1e-4) and sol.upper >= trace_ref * (1 - 1e-4)
    res = common_lyapunov(A)
    assert res.found and np.all(_margins(res.P, A) > 0)
    assert 0 < res.rho <= norm_ref * 1.001 <= res.rho_upper


@pytest.mark.slow
@pytest.mark.parametrize("scale", [5.0])  # s = 2 behaves alike (REF_CONFIGURATION)
def test_scaled_configuration_sets_against_reference_sdp(scale):
    A = _configuration_A(72, scale)
    (trace_ref, _), (norm_ref, _) = REF_CONFIGURATION[scale]
    sol = max_margin(A, tol=1e-4)
    assert sol.lower == pytest.approx(trace_ref, rel=2e-4)
    res = common_lyapunov(A)
    assert res.found and np.all(_margins(res.P, A) > 0) and res.rho <= norm_ref * 1.001


@pytest.mark.slow
def test_boundary_certificate_where_the_reference_is_inaccurate():
    """s = 7.1875: Clarabel reports a slightly negative margin ("optimal_inaccurate"); the
    search finds P, and the margin is far above the rounding error of its own check."""
    A = _configuration_A(72, 7.1875)
    assert REF_CONFIGURATION[7.1875][0][0] < 0
    res = common_lyapunov(A)
    assert res.found
    margins = _margins(res.P, A)
    N, eps = len(A[0]), np.finfo(float).eps
    for k in np.argsort(margins)[:3]:
        # |fl(P A) - P A| <= gamma_N |P| |A| (twice), plus the backward error of eigvalsh
        gamma = N * eps / (1 - N * eps)
        L = res.P @ A[k] + A[k].T @ res.P
        error = 2 * gamma * np.linalg.norm(np.abs(res.P) @ np.abs(A[k])) + N * eps * np.linalg.norm(
            L
        )
        assert margins[k] > 10 * error
        Pm, Am = mpmath.matrix(res.P.tolist()), mpmath.matrix(A[k].tolist())
        with mpmath.workdps(30):
            exact = mpmath.eigsy(-(Pm * Am + Am.T * Pm), eigvals_only=True)
            assert float(min(exact)) == pytest.approx(margins[k], rel=1e-6)


@pytest.mark.parametrize("scale", [7.25, 8.0])
def test_beyond_the_admissible_scale_no_certificate(scale):
    """Both this search and Clarabel see t* ~ 0: reported honestly, not as feasible, with
    both bounds, the reason and what was tried."""
    res = common_lyapunov(_configuration_A(72, scale))
    assert not res.found and res.status == "inconclusive" and res.proof == ""
    assert res.trace_lower <= 0 <= res.trace_upper
    assert abs(REF_CONFIGURATION[scale][0][0]) < 1e-7  # the reference's t* is ~0 too
    assert "stalled" in res.reason and f"{res.trace_upper:.3g}" in res.reason
    assert [t["method"] for t in res.tried][-1] == "interior-point EVP with constraint generation"
    assert len(res.tried) == 4 and all(t["violated"] > 0 for t in res.tried[:3])


def test_alpha_variants_against_reference():
    A = _configuration_A(24, alpha=alpha_from_poles([-0.5] * 7))
    sol = max_margin(A, tol=1e-5)
    assert sol.lower == pytest.approx(REF_ALPHA_HALF[0], rel=1e-4)
    res = common_lyapunov(A)
    assert res.found and np.all(_margins(res.P, A) > 0)
    assert res.rho <= REF_ALPHA_HALF[1] * 1.001 <= res.rho_upper


@pytest.mark.slow
@pytest.mark.parametrize(("poles", "mu"), [([-2.0] * 7, 50.0), ([-1.0] * 7, 500.0)])
def test_certificates_where_the_reference_solvers_failed(poles, mu):
    A = _configuration_A(24, alpha=alpha_from_poles(poles), mu=mu)
    res = common_lyapunov(A)
    assert res.found and _margins(res.P, A).min() > 0


def test_ratio_sets_against_reference():
    A = A_psi(*(lambda u: (u.M, u.M_bar))(ratio_set(PAPER, 72)), ALPHA, MU)
    assert max_margin(A, tol=1e-5).lower == pytest.approx(REF_RATIO[0], rel=1e-4)
    res = common_lyapunov(A)
    assert res.found and res.rho <= REF_RATIO[1] * 1.001 <= res.rho_upper
    wide = ratio_set(PAPER, 16, band=(0.5, 1.9))
    A = A_psi(wide.M, wide.M_bar, ALPHA, MU)
    sol = max_margin(A, tol=1e-5)  # Clarabel's "optimal" is 1e-4 below our checked P's margin
    assert sol.lower == pytest.approx(REF_RATIO_WIDE[0], rel=2e-4)
    assert sol.lower >= REF_RATIO_WIDE[0] and sol.upper >= sol.lower
    wide_res = common_lyapunov(A)
    assert wide_res.found and wide_res.rho <= REF_RATIO_WIDE[1] * 1.01 <= wide_res.rho_upper


def test_unstable_sample_is_proved_infeasible():
    """Beyond the Hurwitz limit ~2.03 the proof is the inertia theorem: H A + A^T H > 0 with a
    positive eigenvalue of H, checked here with numpy (and eig(A) in the right half-plane)."""
    u = ratio_set(PAPER, 16, band=(0.5, 2.05))
    A = A_psi(u.M, u.M_bar, ALPHA, MU)
    res = common_lyapunov(A)
    assert res.status == "infeasible" and res.unstable == (15,) and res.proof == "non_hurwitz"
    assert "not Hurwitz" in res.message and res.worst == 15
    H, a = res.witness, A[15]
    assert np.linalg.eigvalsh(H @ a + a.T @ H)[0] > 0.5 and np.linalg.eigvalsh(H)[-1] > 0
    assert np.linalg.eigvals(a).real.max() > 0


# --------------------------------------------------------------------- the analysis
def test_paper_configuration_analysis_and_dense_verification():
    res = robust_analysis(PAPER, "configuration", samples=72, scale=False)
    d = res.to_dict()
    assert d["hurwitz"] and d["feasible"] and d["verified"]
    assert d["n_samples"] == 72 and d["dense_samples"] == 285
    # P was scaled by (1 + reserve) / (smallest margin of the searched P), so this is -reserve
    # up to eigvalsh rounding of P A + A^T P (|.| ~ 4e7: bound N eps |.| ~ 1.5e-7; measured
    # 1.3e-11); 2e-6 is above the bound, far below any wrong scaling (O(1))
    assert d["worst_lmi_eig"] == pytest.approx(-res.reserve, abs=2e-6)
    denser = configuration_set(PAPER, 401)
    v = verify_certificate(res.P, denser, ALPHA, MU)  # denser still
    assert v.holds and v.margin < 0 and v.P_min_eig > 0
    # v.lmi is lambda_max(P A + A^T P + I) = 1 - lambda_min(-(P A + A^T P)), recomputed here.
    # eigvalsh is backward stable: each eigenvalue to ~N eps |P A + A^T P| (|.| ~ 4e7 here,
    # so ~1.5e-7); 10x that bound, far below the O(1) distinctions drawn below.
    A = A_psi(denser.M, denser.M_bar, ALPHA, MU)
    L = np.einsum("ij,kjl->kil", res.P, A)
    tol = (
        10
        * len(res.P)
        * np.finfo(float).eps
        * np.linalg.norm(L + L.swapaxes(1, 2), 2, (1, 2)).max()
    )
    np.testing.assert_allclose(v.lmi, 1.0 - _margins(res.P, A), rtol=0, atol=tol)
    # A P that violates (15) must not pass: P / 4 gives P A + A^T P <= -(1 + reserve) I / 4,
    # i.e. lambda_max(. + I) ~ 1 - (1 + reserve) / 4 = +0.5 > 0 on the searched samples.
    weak = verify_certificate(res.P / 4, denser, ALPHA, MU)
    assert not weak.holds and weak.strict and weak.margin > 0.4
    assert weak.margin == pytest.approx(1.0 - _margins(res.P / 4, A).min(), abs=tol)
    assert not verify_certificate(-res.P, denser, ALPHA, MU).holds  # P > 0 is required
    assert d["P_cond"] == pytest.approx(v.P_max_eig / v.P_min_eig)
    for key in ("set", "n_samples", "hurwitz", "max_real_eig", "feasible", "worst_lmi_eig",
                "P_cond", "seconds", "margin", "max_real_eig_at"):  # fmt: skip
        assert key in d
    figure = res.plot()
    assert isinstance(figure, Figure) and len(figure.axes) == 2


def test_box_analysis_not_hurwitz_no_certificate():
    res = robust_analysis(PAPER, "box", samples=4, scale=True)
    d = res.to_dict()
    assert not d["hurwitz"] and not d["feasible"] and d["status"] == "infeasible"
    assert d["P_cond"] is None and d["margin"] is None and d["admissible_scale"] is None
    assert d["proof"] == "non_hurwitz" and d["scale"]["proved_inadmissible"] == 0.0
    assert d["scale"]["summary"].startswith("none: no common P_psi even for the nominal arm")
    assert isinstance(res.plot(), Figure)


def test_certificate_file_rechecked_with_numpy_only(tmp_path):
    res = robust_analysis(PAPER, "configuration", samples=24, scale=False)
    path = res.save_certificate(tmp_path / "cert.npz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cert.npz"]  # no temporary left
    with np.load(path, allow_pickle=False) as data:
        P, M, M_bar = data["P"], data["M"], data["M_bar"]
        alpha, mu, nu = data["alpha"], float(data["mu"]), int(data["nu"])
    n = M.shape[-1]
    worst = -np.inf
    for Mk, Mbk in zip(M, M_bar, strict=True):  # eq. (14) written out again, numpy only
        Mi = np.linalg.inv(Mk)
        top = np.hstack([np.kron(np.eye(n), np.eye(nu, k=1)),
                         mu * np.kron(np.eye(n), alpha[::-1][:, None])])  # fmt: skip
        bottom = np.hstack([-np.kron(Mi, np.eye(1, nu)), -mu * (Mi + np.linalg.inv(Mbk))])
        A = np.vstack([top, bottom])
        worst = max(worst, np.linalg.eigvalsh(P @ A + A.T @ P + np.eye(len(P))).max())
    assert np.linalg.eigvalsh(P).min() > 0 and worst <= 0
    check = imdob.robust.certificate.check_certificate(path)
    # the same products and eigvalsh, written twice (bit-identical here); bound as above:
    # 10 N eps |P A + A^T P| with |.| ~ 4e7, i.e. ~2e-6, far below the +0.5 of the tampered P
    tol = 10 * len(P) * np.finfo(float).eps * 5e7
    assert check["holds"] and check["worst_lmi_eig"] == pytest.approx(worst, abs=tol)
    # two backward-stable eigensolvers (equilibrated there, plain here) agree to a few
    # N eps |P| (Weyl)
    eig_tol = 10 * len(P) * np.finfo(float).eps * np.linalg.norm(P, 2)
    assert check["P_min_eig"] == pytest.approx(np.linalg.eigvalsh(P).min(), abs=eig_tol)
    assert check["n_samples"] == len(M) == 24
    # A tampered certificate (P / 4: lambda_max(P A + A^T P + I) ~ +0.5) must fail the re-check.
    with np.load(path, allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}
    arrays["P"] = P / 4
    np.savez(tmp_path / "weak.npz", **arrays)
    weak = imdob.robust.certificate.check_certificate(tmp_path / "weak.npz")
    assert not weak["holds"] and weak["worst_lmi_eig"] > 0.4 and weak["P_min_eig"] > 0
    # An asymmetric P is no certificate of (15), even where x^T P x > 0: eigvalsh would read
    # one triangle only, so the check must look at the symmetric part and say it is not P.
    skew = np.triu(np.ones_like(P), 1) * np.abs(P).max()
    arrays["P"] = P + skew - skew.T  # same symmetric part, same quadratic form
    np.savez(tmp_path / "skew.npz", **arrays)
    skewed = imdob.robust.certificate.check_certificate(tmp_path / "skew.npz")
    assert check["P_symmetric"] and not skewed["P_symmetric"] and not skewed["holds"]
    assert skewed["P_min_eig"] == pytest.approx(check["P_min_eig"], rel=1e-9)


def test_certificate_without_p(tmp_path):
    """The box is not Hurwitz: the file holds the instability witness H instead of P."""
    res = robust_analysis(PAPER, "box", samples=3, scale=False)
    path = res.save_certificate(tmp_path / "none.npz")
    with np.load(path) as data:
        assert not bool(data["found"]) and "P" not in data and str(data["proof"]) == "non_hurwitz"
        k = int(data["H_sample"])
    check = imdob.robust.certificate.check_certificate(path)
    assert check["proof"] == "non_hurwitz" and check["holds"] and check["worst_sample"] == k
    assert check["H_max_eig"] > 0
    with pytest.raises(InputError, match="existing directory"):
        res.save_certificate(tmp_path / "missing" / "x.npz")
    inconclusive = robust_analysis(PAPER, samples=4, scale=False, set_scale=8.0)
    assert inconclusive.search.status == "inconclusive"
    inconclusive.save_certificate(tmp_path / "open.npz")
    check = imdob.robust.certificate.check_certificate(tmp_path / "open.npz")
    assert check["proof"] == "none" and not check["holds"] and "no P" in check["detail"]


def _ratio_hurwitz_limit(mu_over_m_bar: float) -> float:
    """n = 1: first r where s^nu (s + mu/m_bar) + (mu / (r m_bar)) p_alpha has a root on
    the imaginary axis (closed form of the characteristic polynomial; scan + bisection)."""
    p_alpha = np.concatenate(([1.0], np.array(ALPHA)[::-1]))
    nu = len(ALPHA)

    def top(r: float) -> float:
        poly = np.polyadd(np.concatenate(([1.0, mu_over_m_bar], np.zeros(nu))),
                          mu_over_m_bar / r * p_alpha)  # fmt: skip
        return float(np.roots(poly).real.max())

    grid = np.geomspace(1.0, 4.0, 200)
    k = int(np.argmax([top(r) >= 0 for r in grid]))
    lo, hi = grid[k - 1], grid[k]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if top(mid) < 0 else (lo, mid)
    return lo


def test_ratio_admissible_scale_and_hurwitz_limit():
    result = admissible_scale(PAPER, "ratio", 24, rtol=1e-3)
    hi = ratio_set(PAPER, 2).where["ratio"][-1]
    limit = np.log(_ratio_hurwitz_limit(MU)) / np.log(hi)  # r_max^s = ratio limit
    assert result.hurwitz_limit == pytest.approx(limit, rel=2e-3)
    assert 1.0 < result.admissible <= result.hurwitz_limit
    assert result.inadmissible - result.admissible <= 1e-3 * result.inadmissible
    found = {d["scale"]: d["found"] for d in result.tested}
    assert all(found[s] for s in found if s <= result.admissible)
    assert isinstance(result.plot(), Figure)


def test_scale_beyond_double_precision_is_a_clear_error_and_stops_the_bisection(monkeypatch):
    with pytest.raises(InputError, match="scale must keep the scaled inertia well conditioned"):
        configuration_set(PAPER, 4, scale=1e3)  # ratios r^1000: cond ~ 1e34
    # Where the doubling reaches a scale whose inertia cannot be represented (rare: the fast
    # loop usually loses Hurwitz first), that scale counts as not admissible, not as a crash.
    real = imdob.robust.scale.build_set

    def limited(name, scenario, samples, *, scale=1.0, **options):
        if scale > 4:
            raise InputError.rule("scale", "keep the scaled inertia well conditioned", scale)
        return real(name, scenario, samples, scale=scale, **options)

    monkeypatch.setattr(imdob.robust.scale, "build_set", limited)
    res = admissible_scale(PAPER, "configuration", 4)
    statuses = {e["scale"]: e["status"] for e in res.tested}
    assert statuses[8.0] == "unrepresentable" and res.admissible <= 4 < res.inadmissible <= 8
    assert res.hurwitz_limit is not None and res.hurwitz_limit <= 4


def test_time_limit_cuts_the_search_short_and_says_so():
    # [[-1, a], [0, -1]] and its transpose share P = I iff a < 2: feasible, but not at the start
    pair = np.array([[[-1.0, 1.9], [0.0, -1.0]], [[-1.0, 0.0], [1.9, -1.0]]])
    assert common_lyapunov(pair).status == "feasible"
    cut = common_lyapunov(pair, time_limit=1e-9)
    assert cut.status == "inconclusive" and not cut.found and cut.iterations == 0
    assert "the time limit of 1e-09 s was reached" in cut.message
    # robust_analysis passes it on; the bisection counts a cut-short search as no certificate
    res = robust_analysis(PAPER, "ratio", samples=4, time_limit=1e-9)
    assert res.search.status in ("feasible", "inconclusive") and res.scale is not None
    assert all(e["status"] in ("feasible", "inconclusive") for e in res.scale.tested)
    with pytest.raises(InputError, match="time_limit must be > 0"):
        robust_analysis(PAPER, "ratio", samples=4, time_limit=0)
