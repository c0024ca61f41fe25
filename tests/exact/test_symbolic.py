"""Exact derivation of Q_chi (eq. 11) and the pole certificate of 1/(1 - Q_chi)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import sympy as sp

from imdob.errors import InputError
from imdob.exact.certificate import certify_poles
from imdob.exact.numbers import exact_complex, exact_number
from imdob.exact.pole_check import check_poles
from imdob.exact.polynomials import (
    SIGMA,
    alpha_symbols,
    disturbance_polynomial,
    frequency_symbols,
    p_alpha_at_sigma_s,
    realization_matrices,
    s,
    transfer_polynomials,
)
from imdob.observer.filter import InternalModel

J = sp.I  # the imaginary unit


def _pole_set(poles) -> set[tuple[sp.Expr, int]]:
    return {(sp.nsimplify(r), m) for r, m in poles}


# --------------------------------------------------------------------------- the paper
def test_paper_certificate_poles_are_exactly_the_disturbance_frequencies() -> None:
    cert = certify_poles([0, 2, 3, 5])
    assert cert.nu == 7
    assert cert.delta == (0, 900, 0, 361, 0, 38, 0)
    assert cert.alpha == (1, 7, 21, 35, 35, 21, 7)
    assert cert.sigma == sp.Rational(1, 1000)
    expected = {(0, 1), (2 * J, 1), (-2 * J, 1), (3 * J, 1), (-3 * J, 1), (5 * J, 1), (-5 * J, 1)}
    assert set(cert.poles) == expected  # exact SymPy numbers, each simple
    assert set(cert.expected_poles) == expected
    assert cert.verified and cert.assumptions == () and cert.check.conditions == ()
    assert all(value is True for value in cert.checks.values())
    target = s * (s**2 + 4) * (s**2 + 9) * (s**2 + 25) / (s + 1000) ** 7
    assert sp.cancel(cert.one_minus_q_factored - target) == 0
    assert sp.cancel(cert.one_minus_q - target) == 0
    assert sp.cancel(cert.inverse * target - 1) == 0
    assert sp.cancel(cert.q + target - 1) == 0
    # |1 - Q(j w_k)| from the scaled float realization; the exact value is 0, so this is the
    # rounding of Q ~ 1 (measured 1 eps here, <= 2 eps in test_internal_model): 4 eps.
    assert cert.max_abs_one_minus_q_at_frequencies <= 4 * np.finfo(float).eps


def test_float_notch_depth_is_read_from_the_scaled_realization(monkeypatch) -> None:
    """The cross-check number is max_k |1 - Q(j w_k)| of InternalModel.q, not a constant: with
    a Q that misses by 1e-6 + 1e-7 k at the k-th frequency, it reports the largest miss."""
    seen = []

    def off_by(self, points):
        seen.append(np.asarray(points))
        return 1.0 - 1e-6 - 1e-7 * np.arange(np.size(points))

    monkeypatch.setattr(InternalModel, "q", off_by)
    cert = certify_poles([0, 2, 3])
    assert cert.max_abs_one_minus_q_at_frequencies == pytest.approx(1.2e-6, rel=1e-9)
    np.testing.assert_array_equal(seen[-1], [0j, 2j, 3j])  # evaluated at j w_k


def test_exact_polynomials_match_the_floating_point_model() -> None:
    """Coefficients of the exact Q against InternalModel's float polynomials at sigma = 0.1.

    Each float coefficient is a few roundings of alpha_k sigma^k (numerator: minus sigma^7
    delta_k, at most 2% of it, so no real cancellation); measured 2 eps both, rtol 1e-14."""
    cert = certify_poles([0, 2, 3, 5], sigma="0.1")
    im = InternalModel.design([0, 2, 3, 5], 0.1)
    np.testing.assert_array_equal(im.disturbance.delta, [float(d) for d in cert.delta])
    num, den = sp.fraction(sp.cancel(cert.q))
    scale = float(sp.Poly(den, s).LC()) / im.denominator[0]
    np.testing.assert_allclose(
        [float(c) / scale for c in sp.Poly(den, s).all_coeffs()], im.denominator, rtol=1e-14
    )
    np.testing.assert_allclose(
        [float(c) / scale for c in sp.Poly(num, s).all_coeffs()], im.numerator, rtol=1e-14
    )


# --------------------------------------------------------------------------- structure = direct
@pytest.mark.parametrize("frequencies", [[0], [2], [0, 3]], ids=["nu1", "nu2", "nu3"])
def test_structural_transfer_function_equals_direct_derivation(frequencies) -> None:
    """C (sI - A)^-1 B by matrix algebra and cancel (slow, small nu only) vs the structure."""
    D = disturbance_polynomial(frequencies)
    nu = D.degree()
    alpha = alpha_symbols(nu)
    A, B, C = realization_matrices(D.all_coeffs()[1:][::-1], alpha, SIGMA)
    direct = sp.cancel((C * (s * sp.eye(nu) - A).LUsolve(B))[0, 0])
    num, den = transfer_polynomials(A, B, C)
    assert sp.cancel(direct - num.as_expr() / den.as_expr()) == 0
    assert sp.cancel((s * sp.eye(nu) - A).det() - den.as_expr()) == 0
    # and the identity 1 - Q = sigma^nu D(s) / p_alpha(sigma s) of docs/theory.md, section 5
    identity = SIGMA**nu * D.as_expr() / p_alpha_at_sigma_s(alpha, SIGMA).as_expr()
    assert sp.cancel(1 - direct - identity) == 0


def test_structural_derivation_with_symbolic_frequencies_equals_direct() -> None:
    (w,) = frequency_symbols(1)
    D = disturbance_polynomial([0, w])
    A, B, C = realization_matrices(D.all_coeffs()[1:][::-1], alpha_symbols(3), SIGMA)
    direct = (C * (s * sp.eye(3) - A).LUsolve(B))[0, 0]
    num, den = transfer_polynomials(A, B, C)
    assert sp.cancel(direct - num.as_expr() / den.as_expr()) == 0


def test_transfer_polynomials_refuses_a_matrix_not_in_observable_canonical_form() -> None:
    A, B, C = realization_matrices([0, 4], [1, 2], sp.Rational(1, 2))
    with pytest.raises(ValueError, match="observable canonical form"):
        transfer_polynomials(A.T, B, C)


# --------------------------------------------------------------------------- symbolic inputs
def test_fully_symbolic_alpha_and_sigma_for_nu_7() -> None:
    """The report's case; measured ~0.1 s (a naive simplify takes minutes to hours)."""
    cert = certify_poles([0, 2, 3, 5], symbolic=True)
    assert cert.alpha == alpha_symbols(7) and cert.sigma == SIGMA
    assert set(cert.poles) == set(certify_poles().poles)
    assert cert.verified
    # Coprimality cannot be decided for symbolic alpha: reported as conditions.
    assert cert.checks["no_pole_cancelled"] is None
    assert cert.check.conditions[0] == sp.Symbol("alpha_1", real=True)  # p_alpha(0) != 0
    assert len(cert.check.conditions) == 7
    assert any("Hurwitz" in a for a in cert.assumptions)
    target = SIGMA**7 * s * (s**2 + 4) * (s**2 + 9) * (s**2 + 25)
    p_alpha = p_alpha_at_sigma_s(cert.alpha, SIGMA).as_expr()
    assert sp.cancel(cert.one_minus_q * p_alpha - target) == 0
    assert cert.max_abs_one_minus_q_at_frequencies is None


def test_symbolic_frequencies_keep_symbolic_poles() -> None:
    cert = certify_poles([0, 2, 3, 5], symbolic=True, symbolic_frequencies=True)
    w1, w2, w3 = frequency_symbols(3)
    assert cert.frequencies == (0, w1, w2, w3)
    assert set(cert.poles) == {(0, 1)} | {(k * J * w, 1) for w in (w1, w2, w3) for k in (1, -1)}
    assert cert.verified
    assert any("pairwise distinct" in a for a in cert.assumptions)


def test_symbolic_frequencies_with_numeric_alpha_and_sigma() -> None:
    cert = certify_poles([2, 7], symbolic_frequencies=True)
    assert cert.verified and cert.frequencies == frequency_symbols(2)
    assert cert.checks["no_pole_cancelled"] is None  # p_alpha(sigma j w_k) != 0: a condition


def test_symbolic_sigma_with_numeric_alpha_decides_coprimality() -> None:
    cert = certify_poles([0, 2], sigma=SIGMA)
    # p_alpha(0) = 1 != 0 is decided; p_alpha(+-2 j sigma) is not (SymPy cannot, for sigma > 0).
    assert cert.verified
    assert sp.Integer(1) not in cert.check.conditions


# --------------------------------------------------------------------------- failing certificates
def test_check_fails_when_the_numerator_does_not_match() -> None:
    expected = [(0, 1), (2 * J, 1), (-2 * J, 1)]
    wrong_root = check_poles(sp.Poly(s * (s**2 + 5), s), sp.Poly((s + 1) ** 3, s), expected)
    assert wrong_root.resolved and wrong_root.coprime and not wrong_root.matches
    assert not wrong_root.verified
    double = check_poles(sp.Poly(s * (s**2 + 4) ** 2, s), sp.Poly((s + 1) ** 5, s), expected)
    assert not double.verified and (2 * J, 2) in double.poles
    missing = check_poles(sp.Poly(s**2 + 4, s), sp.Poly((s + 1) ** 2, s), expected)
    assert not missing.verified


def test_check_fails_when_p_alpha_cancels_a_pole() -> None:
    """Only a non-Hurwitz p_alpha can share a root with D: p_alpha(p) = (p^2 + 1)(p + 1) has
    roots +-j, and with sigma = 1/2, p_alpha(sigma s) vanishes at s = +-2j."""
    sigma = sp.Rational(1, 2)
    alpha = (1, 1, 1)
    with pytest.raises(InputError, match="Hurwitz"):
        certify_poles([0, 2], sigma=sigma, alpha=alpha)
    D = disturbance_polynomial([0, 2])
    A, B, C = realization_matrices(D.all_coeffs()[1:][::-1], alpha, sigma)
    num, den = transfer_polynomials(A, B, C, sigma**3)
    one_minus = den - num
    assert (one_minus * 8 - D).is_zero  # sigma^nu D(s), sigma^nu = 1/8
    assert sp.gcd(one_minus, den).monic().as_expr() == s**2 + 4  # SymPy's gcd agrees
    check = check_poles(one_minus, den, [(0, 1), (2 * J, 1), (-2 * J, 1)])
    assert check.coprime is False and set(check.cancelled) == {2 * J, -2 * J}
    assert check.poles == ((0, 1),)
    assert not check.verified


def test_symbolic_check_detects_a_cancellation() -> None:
    """alpha_1 = 0 puts a root of p_alpha at 0, cancelling the integrator, for every sigma."""
    D = disturbance_polynomial([0, 2])
    A, B, C = realization_matrices(D.all_coeffs()[1:][::-1], (0, 1, 1), SIGMA)
    num, den = transfer_polynomials(A, B, C, SIGMA**3)
    check = check_poles(den - num, den, [(0, 1), (2 * J, 1), (-2 * J, 1)])
    assert check.coprime is False and check.cancelled == (0,)
    assert not check.verified


# --------------------------------------------------------------------------- any frequency set
@pytest.mark.parametrize(
    ("frequencies", "roots"),
    [
        (["1.5", "7"], [sp.Rational(3, 2), 7]),
        ([1.5, 7.0], [sp.Rational(3, 2), 7]),
        (["0"], []),
        (["0.1", "1/3", "2.75"], [sp.Rational(1, 10), sp.Rational(1, 3), sp.Rational(11, 4)]),
        ([0, 1, 2, 3, 4, 5, 6, 7], [1, 2, 3, 4, 5, 6, 7]),
        (["0.5", "1", "1.5", "2", "2.5", "3", "3.5", "4"], [sp.S(k) / 2 for k in range(1, 9)]),
        ([sp.pi / 5], [sp.pi / 5]),
    ],
    ids=["decimal-text", "floats", "zero", "non-integer", "eight", "eight-non-integer", "pi"],
)
def test_any_frequency_set_is_certified(frequencies, roots) -> None:
    cert = certify_poles(frequencies)
    has_zero = any(str(w) == "0" or w == 0 for w in frequencies)
    expected = ({(0, 1)} if has_zero else set()) | {(k * J * w, 1) for w in roots for k in (1, -1)}
    assert set(cert.poles) == expected
    assert cert.verified and cert.assumptions == ()
    assert cert.nu == len(expected)


@pytest.mark.parametrize(
    "alpha_poles", [[-1, -2 + 1j, -2 - 1j], ["-0.5", "-3", "-10"], [-1, -1, -1]]
)
def test_other_alpha_poles_and_sigma(alpha_poles) -> None:
    cert = certify_poles([0, 2], alpha_poles=alpha_poles, sigma="0.25")
    assert cert.verified and all(a.is_Rational for a in cert.alpha)
    # p_alpha(sigma s) = prod (sigma s - r), exactly
    product = sp.Mul(*[cert.sigma * s - exact_complex("r", r) for r in alpha_poles])
    assert sp.expand(p_alpha_at_sigma_s(cert.alpha, cert.sigma).as_expr() - product) == 0


def test_alpha_coefficients_may_be_given_directly() -> None:
    cert = certify_poles([3], alpha=["1", "2"], sigma=0.01)
    assert cert.alpha == (1, 2) and cert.sigma == sp.Rational(1, 100) and cert.verified


# --------------------------------------------------------------------------- exact numbers
@pytest.mark.parametrize(
    ("value", "exact"),
    [
        ("1.5", sp.Rational(3, 2)),
        (" 1e-3 ", sp.Rational(1, 1000)),
        ("1/3", sp.Rational(1, 3)),
        ("-2.50", sp.Rational(-5, 2)),
        (0.1, sp.Rational(1, 10)),  # shortest repr, not the binary double
        (7, sp.Integer(7)),
        (np.float64(0.3), sp.Rational(3, 10)),
        ("pi/5", sp.Rational(repr(math.pi / 5))),  # evaluated, then rationalised
        (sp.pi / 5, sp.pi / 5),
    ],
)
def test_exact_number(value, exact) -> None:
    assert exact_number("x", value) == exact


@pytest.mark.parametrize(
    ("value", "rule"),
    [
        ("abc", "be a number or an arithmetic expression"),
        ("nan", "must be a number or an arithmetic expression of numbers, pi and e"),
        (float("inf"), "be a finite real number"),
        ("1e999", "representable"),
        ("1e-400", "representable"),
        ("1/0", "not divide by zero"),
        (True, "be a real number"),
        (sp.Symbol("y"), "be an exact real number"),
    ],
)
def test_exact_number_rejects(value, rule: str) -> None:
    with pytest.raises(InputError, match=r"^x must ") as info:
        exact_number("x", value)
    assert rule in str(info.value)


def test_exact_complex_and_conjugate_pairs() -> None:
    assert exact_complex("r", -0.5 + 0.25j) == sp.Rational(-1, 2) + J / 4
    with pytest.raises(InputError, match="exact conjugate"):
        certify_poles([2], alpha_poles=[-1 + 0.1j, -1 - 0.1000000001j])


def test_symbolic_rejects_numeric_alpha_or_sigma() -> None:
    with pytest.raises(InputError, match="symbolic"):
        certify_poles([2], symbolic=True, sigma=0.1)


# --------------------------------------------------------------------------- outputs
def test_to_dict_has_the_design_keys_and_is_json() -> None:
    data = certify_poles().to_dict()
    for key in (
        "nu",
        "delta",
        "alpha",
        "one_minus_Q",
        "poles",
        "expected_poles",
        "verified",
        "max_abs_one_minus_Q_at_frequencies",
        "seconds",
    ):
        assert key in data
    assert data["one_minus_Q"] == "s*(s**2 + 4)*(s**2 + 9)*(s**2 + 25)/(s + 1000)**7"
    assert {"re": 0.0, "im": 5.0, "multiplicity": 1, "exact": "5*I"} in data["poles"]
    json.dumps(data, allow_nan=False)
    symbolic = certify_poles(symbolic=True, symbolic_frequencies=True).to_dict()
    assert symbolic["max_abs_one_minus_Q_at_frequencies"] is None
    assert {"re": 0.0, "im": "w_1", "multiplicity": 1, "exact": "I*w_1"} in symbolic["poles"]
    json.dumps(symbolic, allow_nan=False)


def test_latex_strings() -> None:
    latex = certify_poles([0, 2]).latex
    assert latex["one_minus_Q"] == r"\frac{s \left(s^{2} + 4\right)}{\left(s + 1000\right)^{3}}"
    assert latex["poles"] == r"\{0, 2 i, - 2 i\}"
    assert set(latex) == {"Q", "one_minus_Q", "inverse_one_minus_Q", "poles"}
