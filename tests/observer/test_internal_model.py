"""The observer filter Q_chi of eq. (11): both realizations, their agreement and their accuracy.

References are independent of imdob: exact SymPy arithmetic on the matrices of (11), typed
here from docs/theory.md, section 4 (``C (sI - A)^-1 B`` solved with rationals), and closed-form
steady states.
"""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from imdob.errors import InputError
from imdob.observer.filter import DisturbanceModel, InternalModel, alpha_from_poles

PAPER = (0.0, 2.0, 3.0, 5.0)
#: Generic test points [rad/s] from 0.05 to 2000, avoiding the disturbance frequencies.
GENERIC = np.logspace(np.log10(0.05), np.log10(2000.0), 37)
SIGMAS_TREND = (0.3, 0.1, 0.01, 1e-3, 1e-4)


def _eq11(frequencies, sigma: sp.Rational) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """(A, B, C) of eq. (11) as docs/theory.md (section 4) writes them, exactly, for alpha roots
    all at -1.

    D(s) = s^[0 in W] prod (s^2 + w^2), A = A_nu - Delta_sigma^-1 alpha^fl C_nu,
    B = Delta_sigma^-1 alpha^fl - delta^fl, C = C_nu; nothing from imdob.
    """
    s, p = sp.Symbol("s"), sp.Symbol("p")
    W = [sp.Rational(repr(float(f))) for f in frequencies]
    D = sp.Poly(sp.Mul(*[s if w == 0 else s**2 + w**2 for w in W]), s)
    nu = D.degree()
    delta_fl = sp.Matrix(D.all_coeffs()[1:])  # (delta_nu, ..., delta_1)
    alpha_fl = sp.Matrix(sp.Poly((p + 1) ** nu, p).all_coeffs()[1:])  # (alpha_nu, ..., alpha_1)
    Delta_inv = sp.diag(*[sigma**-k for k in range(1, nu + 1)])
    A_nu = sp.Matrix(nu, nu, lambda i, j: int(j == i + 1))
    C_nu = sp.Matrix([[1] + [0] * (nu - 1)])
    return A_nu - Delta_inv * alpha_fl * C_nu, Delta_inv * alpha_fl - delta_fl, C_nu


def _exact_q(frequencies, sigma_text: str, w: float) -> sp.Expr:
    """Q_chi(j w) from the matrices of (11) in exact rational arithmetic (direct solve)."""
    A, B, C = _eq11(frequencies, sp.Rational(sigma_text))
    nu = A.rows
    z = sp.I * sp.Rational(repr(float(w)))
    # Gaussian-rational LU (SymPy's DomainMatrix over QQ<I>): exact and ~2 ms for nu = 7.
    M = DomainMatrix.from_Matrix(z * sp.eye(nu) - A).convert_to(sp.QQ_I)
    x = M.lu_solve(DomainMatrix.from_Matrix(B).convert_to(sp.QQ_I)).to_Matrix()
    return (C * x)[0, 0]


def _value(x: sp.Expr) -> complex:
    return complex(sp.N(x, 40))


def _response(system: control.LTI, w: np.ndarray) -> np.ndarray:
    return np.array([complex(system(1j * x)) for x in w])


# --------------------------------------------------------------------------- polynomials
def test_disturbance_polynomial_of_the_paper_set() -> None:
    model = DisturbanceModel.from_frequencies([5, 0, 3, 2])
    assert model.frequencies == PAPER
    assert model.nu == 7
    # s (s^2 + 4)(s^2 + 9)(s^2 + 25) = s^7 + 38 s^5 + 361 s^3 + 900 s
    np.testing.assert_array_equal(model.polynomial, [1, 0, 38, 0, 361, 0, 900, 0])
    np.testing.assert_array_equal(model.delta, [0, 900, 0, 361, 0, 38, 0])


def test_alpha_from_poles_is_binomial_by_default() -> None:
    im = InternalModel.design(PAPER, 0.001)
    np.testing.assert_array_equal(im.alpha, [1, 7, 21, 35, 35, 21, 7])
    # (p + 1)(p^2 + 4 p + 5) = p^3 + 5 p^2 + 9 p + 5: small integers, exact up to rounding
    np.testing.assert_allclose(alpha_from_poles([-1, -2 + 1j, -2 - 1j]), [5, 9, 5], rtol=1e-14)
    # (p + 1)(p + 2)(p + 4) = p^3 + 7 p^2 + 14 p + 8: alpha is (alpha_1, ..., alpha_nu), the
    # constant coefficient first ([5, 9, 5] above reads the same either way)
    np.testing.assert_allclose(alpha_from_poles([-1, -2, -4]), [8, 14, 7], rtol=1e-14)


# --------------------------------------------------------------------------- same transfer function
@pytest.mark.parametrize("sigma", ["0.3", "0.1"])
def test_realizations_have_the_same_transfer_function(sigma: str) -> None:
    im = InternalModel.design(PAPER, float(sigma))
    paper = _response(im.paper_realization(), GENERIC)
    scaled = _response(im.scaled_realization(), GENERIC)
    structural = _response(im.transfer_function(), GENERIC)
    exact = np.array([_value(_exact_q(PAPER, sigma, w)) for w in GENERIC])
    # |Q| is between ~1e-7 (far above 1/sigma) and ~1; relative error budget: a few hundred
    # eps times cond of the solve (cond(A) <= 1.5e7 for (11) at sigma = 0.1, measured
    # relative errors <= 5e-14 for (11) and <= 2e-15 for the scaled realization).
    np.testing.assert_allclose(scaled, structural, rtol=1e-12)
    np.testing.assert_allclose(paper, scaled, rtol=1e-12)
    np.testing.assert_allclose(scaled, exact, rtol=1e-13)
    np.testing.assert_allclose(paper, exact, rtol=1e-12)
    np.testing.assert_allclose(im.q(1j * GENERIC), exact, rtol=1e-13)


def test_realizations_have_the_same_poles_and_zeros_structure() -> None:
    """Poles are the roots of p_alpha(sigma s): r / sigma for r in {-1, -2, -3}, sigma = 0.3.
    Simple, well separated eigenvalues of a 3 x 3 matrix: a few eps; rtol 1e-12."""
    im = InternalModel.design([0, 2], 0.3, alpha_poles=[-1, -2, -3])
    for system in (im.paper_realization(), im.scaled_realization()):
        poles = control.poles(system)
        np.testing.assert_array_equal(poles.imag, 0.0)
        np.testing.assert_allclose(np.sort(poles.real), [-10, -20 / 3, -10 / 3], rtol=1e-12)


# --------------------------------------------------------------------------- the notch
@pytest.mark.parametrize("sigma", [0.3, 0.1, 1e-3])
def test_one_minus_q_vanishes_at_the_disturbance_frequencies(sigma: float) -> None:
    im = InternalModel.design(PAPER, sigma)
    scaled = im.scaled_realization()
    eps = np.finfo(float).eps
    at = np.abs(1 - _response(scaled, np.array(PAPER)))
    assert np.all(at <= 4 * eps), at  # measured <= 4.5e-16 (2 eps)
    assert np.all(im.one_minus_q(1j * np.array(PAPER)) == 0)  # factored form: exactly zero
    if sigma >= 0.1:
        # It is a notch, not a flat floor: next to the frequencies |1 - Q| is >= 1e-6.
        beside = np.abs(1 - _response(scaled, np.array(PAPER[1:]) * 1.05))
        assert np.all(beside > 1e-6), beside


def test_factored_one_minus_q_keeps_relative_accuracy_where_one_minus_q_of_q_does_not() -> None:
    """In-band, |1 - Q| ~ sigma^nu |D| / p(0) is far below eps: ``1 - Q(jw)`` from *any*
    realization, (11) or scaled, cancels to rounding noise; that loss is not specific to (11).
    ``InternalModel.one_minus_q`` (the factored form ``D(s) / prod(s - r/sigma)``) keeps full
    relative accuracy, which is why imdob evaluates the sensitivity that way."""
    im = InternalModel.design(PAPER, 1e-3)
    w = np.array([0.5, 1.0, 4.0, 10.0])
    exact = np.array([_value(1 - _exact_q(PAPER, "0.001", x)) for x in w])
    assert np.all(np.abs(exact) < 1e-13)
    np.testing.assert_allclose(im.one_minus_q(1j * w), exact, rtol=1e-12)
    for system in (im.paper_realization(), im.scaled_realization()):
        naive = 1 - _response(system, w)
        assert np.max(np.abs(naive - exact) / np.abs(exact)) > 1e-3


# --------------------------------------------------------------------------- where (11) breaks
def _late_step_error(system: control.StateSpace, sigma: float) -> tuple[float, float]:
    """Step response on [0, 100 sigma] (2001 samples, exact ZOH discretization of a step).

    Q(0) = 1 because 0 is in the frequency set, and the transient ~ exp(-t/sigma) (t/sigma)^6
    is below 1e-18 for t >= 60 sigma, so the exact output there is 1. Returns the worst
    ``|y - 1|`` there and the largest state magnitude.
    """
    t = sigma * np.linspace(0.0, 100.0, 2001)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ill-conditioned expm for (11) may warn
        response = control.forced_response(system, t, np.ones_like(t))
    y = np.asarray(response.outputs).ravel()
    return float(np.max(np.abs(y[t >= 60 * sigma] - 1.0))), float(np.max(np.abs(response.states)))


def test_eq11_loses_accuracy_as_sigma_shrinks_while_scaled_does_not() -> None:
    """Measured (python-control 0.10.2, NumPy 2.4), worst |y - 1| after the transient:

    ======  =========  =========  ===============  ==========
    sigma   eq. (11)   scaled     max |chi| (11)   max |eta|
    ======  =========  =========  ===============  ==========
    0.3     0          1.8e-15    9.0e+02          4.0
    0.1     6.7e-16    2.2e-16    9.3e+04          3.9
    0.01    1.4e-12    5.6e-16    9.2e+10          3.9
    1e-3    5.4e-12    6.7e-16    9.2e+16          3.9
    1e-4    8.4e-09    5.6e-16    9.2e+22          3.9
    ======  =========  =========  ===============  ==========

    The states of (11) grow like sigma^(1 - nu) (chi = sigma Delta_sigma^-1 eta) and the
    matrix entries like sigma^-nu, so rounding scales with them; the scaled realization's
    states and error do not depend on sigma. Tolerances below leave >= 1.5 decades of margin.
    """
    errors = {}
    for sigma in SIGMAS_TREND:
        im = InternalModel.design(PAPER, sigma)
        errors[sigma] = (
            _late_step_error(im.paper_realization(), sigma),
            _late_step_error(im.scaled_realization(), sigma),
        )
    for sigma, (_, (scaled_error, scaled_states)) in errors.items():
        assert scaled_error < 1e-13, (sigma, scaled_error)  # ~10 eps: stays accurate
        assert scaled_states < 10.0
    paper = {sigma: value[0] for sigma, value in errors.items()}
    assert paper[0.1][0] < 1e-13  # (11) is fine while sigma^-nu is moderate
    assert paper[1e-4][0] > 1e-11  # ... and degrades by orders of magnitude as sigma shrinks
    assert paper[1e-4][0] > 1e3 * max(paper[0.3][0], paper[0.1][0], 1e-15)
    states = [paper[sigma][1] for sigma in SIGMAS_TREND]
    assert states == sorted(states) and states[-1] > 1e20  # |chi| ~ sigma^(1 - nu)


def test_eq11_drifts_from_scaled_on_the_paper_disturbance() -> None:
    """The paper's setting: tau = disturbance of joint 1, t in [0, 10] s, 10001 samples.

    Both realizations see the same sampled input and discretization, so their difference is
    rounding alone. Measured max |y_(11) - y_scaled| over t in [5, 10] s: 3.4e-14 (sigma 0.3),
    1.8e-14 (0.1), 9.9e-11 (0.01), 5.1e-7 (1e-3), 3.7e-2 (1e-4). The scaled realization's
    rounding does not depend on sigma (previous test), so the growth is the error of (11).
    """
    t = np.linspace(0.0, 10.0, 10001)
    d = 5 * np.sin(2 * t + np.pi / 5) + 3 * np.sin(3 * t + np.pi / 6) + np.sin(5 * t) + 3
    gaps = {}
    for sigma in (0.1, 1e-3, 1e-4):
        im = InternalModel.design(PAPER, sigma)
        outputs = []
        for system in (im.paper_realization(), im.scaled_realization()):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                outputs.append(np.asarray(control.forced_response(system, t, d).outputs).ravel())
        gaps[sigma] = float(np.max(np.abs(outputs[0] - outputs[1])[t >= 5.0]))
    assert gaps[0.1] < 1e-12
    assert gaps[1e-3] > 1e-9  # the paper's sigma: a disagreement of ~1e-6 N m
    assert gaps[1e-4] > 1e-4


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: DisturbanceModel.from_frequencies([]), "frequencies must be a non-empty set"),
        (lambda: DisturbanceModel.from_frequencies([2, -1]), "frequencies must be >= 0"),
        (lambda: DisturbanceModel.from_frequencies([2, 2.0]), "not repeat a frequency, got 2.0"),
        (lambda: DisturbanceModel.from_frequencies([np.nan]), "finite"),
        (lambda: InternalModel.design([2], 1.0), "sigma must be in (0, 1), got 1.0"),
        (lambda: InternalModel.design([2], 0.1, alpha_poles=[1, -1]), "got root 1.0"),
        (lambda: InternalModel.design([2], 0.1, alpha_poles=[-1]), "have nu = 2 entries"),
        (lambda: InternalModel.design([2], 0.1, alpha_poles=[-1 + 1j, -1]), "without -1-1j"),
        (lambda: InternalModel.design([2], 0.1, alpha=[1, -1]), "p_alpha Hurwitz"),
        # (p^2 + 1)(p + 1): roots +-j on the axis; np.roots alone gives Re = -7.8e-16 there.
        (lambda: InternalModel.design([0, 2], 0.5, alpha=[1, 1, 1]), "p_alpha Hurwitz"),
    ],
)
def test_bad_input_is_one_line_naming_the_rule(call, message: str) -> None:
    with pytest.raises(InputError) as info:
        call()
    text = str(info.value)
    assert message in text and "\n" not in text and "np.float64" not in text
