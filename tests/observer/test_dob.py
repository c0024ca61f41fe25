"""The classical DOB plug-in (imdob.observer.dob) against independent constructions."""

from __future__ import annotations

from math import comb

import control
import numpy as np
import pytest
from acceleration_reference import (
    CONTEXT,
    POINTS,
    PaperRun,
    assert_close,
    check_siso_loop,
    check_terms_against_linear_system,
    digital_context,
    digital_errors,
    digital_poles,
    error_response_from_terms,
    paper_loop,
    run_error_form,
    run_physical,
    sampled_data_run,
    simulate_against_physical,
)

from imdob.errors import InputError
from imdob.observer import OBSERVERS, ClassicalDOB
from imdob.scenario.model import load_scenario


@pytest.fixture(scope="module")
def scenario():
    return load_scenario()


# --------------------------------------------------------------------- parameters
def test_registered_after_chen_with_paper_defaults():
    assert OBSERVERS.names[:3] == ("proposed", "chen", "dob")
    dob = ClassicalDOB.from_table({}, "observer.dob", CONTEXT)
    assert dob == ClassicalDOB(1000.0, 2)
    assert ClassicalDOB.from_table(dob.to_table(), "observer.dob", CONTEXT) == dob
    assert ClassicalDOB.from_table({"omega_q": "500*2", "order": 3}, "observer.dob", CONTEXT) == (
        ClassicalDOB(1000.0, 3)
    )
    assert dob.replace(order=4).order == 4


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"omega_q": 0}, "observer.dob.omega_q must be > 0, got 0"),
        ({"omega_q": "x"}, "observer.dob.omega_q"),
        ({"order": 0}, "observer.dob.order must be in 1..8, got 0"),
        ({"order": 9}, "observer.dob.order must be in 1..8, got 9"),
        ({"order": 2.0}, "observer.dob.order must be an integer, got 2.0"),
        ({"order": True}, "observer.dob.order must be an integer, got True"),
        ({"bandwidth": 1.0}, "observer.dob.bandwidth must be one of omega_q, order"),
    ],
)
def test_table_errors_are_one_line(table, message):
    with pytest.raises(InputError, match=message.replace(".", r"\.").replace("(", r"\(")) as err:
        ClassicalDOB.from_table(table, "observer.dob", CONTEXT)
    assert "\n" not in str(err.value)


def test_constructor_validates():
    with pytest.raises(InputError, match=r"observer\.dob\.omega_q must be > 0"):
        ClassicalDOB(-1.0)
    with pytest.raises(InputError, match=r"observer\.dob\.order must be an integer"):
        ClassicalDOB(order=1.5)


# --------------------------------------------------------------------- linear
@pytest.mark.parametrize("order", [1, 2, 3, 5])
def test_filter_pair_is_the_binomial_low_pass(order):
    """``Q = (w/(s+w))^r`` and ``1 - Q = sum_(k=1..r) C(r,k) s^k w^(r-k) / (s+w)^r`` (the
    expanded numerator, every coefficient positive: no cancellation on these points, so 1e-13
    is a few ulps times r)."""
    w = 800.0
    dob = ClassicalDOB(w, order)
    q, a = dob.filter_pair(POINTS)
    ref_q = w**order / (POINTS + w) ** order
    ref_a = sum(comb(order, k) * POINTS**k * w ** (order - k) for k in range(1, order + 1))
    np.testing.assert_allclose(q, ref_q, rtol=1e-13)
    np.testing.assert_allclose(a, ref_a / (POINTS + w) ** order, rtol=1e-13)
    assert dob.filter_pair(np.array([0.0]))[1][0] == 0  # the zero at s = 0 is exact


@pytest.mark.parametrize("order", [1, 2, 3])
def test_frequency_terms_equal_the_linear_system(order):
    """``(I + G_tau)^-1 = B / a`` and ``(I + G_tau)^-1 G_w s = h2 s^2 / a`` with ``G`` the
    transfer matrix of linear_system (:func:`check_terms_against_linear_system`). Entries of
    A reach omega_q^2 = 1e6 while the solved values are O(1): 1e-9 (relative to the largest
    entry) leaves a factor 1e3 over the ~1e-12 rounding observed. The maps: Q exactly, and
    the residual against its definition ``s^2 (a M + h2 - B M-bar)`` (which cancels: 1e-9)."""
    loop = paper_loop()
    dob = ClassicalDOB(1000.0, order)
    check_terms_against_linear_system(dob, loop, POINTS, 1e-9)
    terms = dob.frequency_terms(loop, POINTS, maps=True)
    q = dob.filter_pair(POINTS)[0][:, None, None]
    np.testing.assert_allclose(terms["Q"], q * np.eye(loop.n), rtol=1e-14)
    ss = POINTS[:, None, None]
    residual = ss**2 * (terms["a"] * loop.M + terms["h2"] - loop.M_bar)
    np.testing.assert_allclose(terms["residual"], residual, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("joint", [0, 1])
def test_siso_loop_against_python_control(joint):
    """e / tau_d and the closed-loop poles of a SISO joint (m = M_jj, m-bar = M-bar_jj) against
    an interconnection of control.tf blocks: Q(s), the plant 1/(m s^2), the outer loop
    (:func:`check_siso_loop`). State-space evaluations of the interconnection agree to
    ~1e-12 relative: 1e-9; the poles near -omega_q (multiplicity r = 2, split by m != m-bar)
    are conditioned like sqrt(eps) at worst: 1e-6 relative."""
    dob = ClassicalDOB()
    s = control.tf("s")
    q_filter = (dob.omega_q / (s + dob.omega_q)) ** dob.order
    check_siso_loop(dob, q_filter, joint, rtol=1e-9, pole_rtol=1e-6)


def test_steady_state_rejects_constants_not_sinusoids(scenario):
    """r >= 1: ``e / tau_d`` is exactly 0 at s = 0 (the simple zero of 1 - Q) but not at the
    disturbance's 2 rad/s, where the proposed observer's internal model gives an exact 0."""
    loop = paper_loop(scenario)
    for order in (1, 2, 4):
        e = error_response_from_terms(ClassicalDOB(order=order), loop, np.array([0j, 2j]))
        assert np.all(e[0] == 0)
        # |1 - Q(2j)| ~ 2 r / omega_q = 4e-3 r; e/tau_d ~ (1 - Q) / (M-bar kp): > 1e-5
        assert np.linalg.norm(e[1], 2) > 1e-5
    proposed = error_response_from_terms(scenario.observer("proposed"), loop, np.array([2j]))
    assert np.all(proposed == 0)


# --------------------------------------------------------------------- nonlinear
def _physical_dob(dob: ClassicalDOB):
    """The DOB as defined: ``x_1' = w (q'' - u - x_1)`` with the plant's ``q''`` (available
    in a simulation), ``x_k' = w (x_(k-1) - x_k)``, ``f-hat = x_r``; state ``x`` (n, r)."""
    w, r = dob.omega_q, dob.order

    def rhs(x, q, dq, acc, u):
        x = x.reshape(-1, r)
        prev = np.column_stack([acc - u, x[:, :-1]])
        return (w * (prev - x)).ravel()

    return rhs, lambda x, q, dq: x.reshape(-1, r)[:, -1]


@pytest.mark.parametrize("order", [1, 2])
def test_error_form_against_a_physical_solve_ivp(scenario, order):
    """The loop the ErrorForm implies against a plain right-hand side in physical coordinates
    (the observer run on the plant's q'', not the z_1 realisation) on the paper arm over 1 s.
    Both integrated with rtol 1e-10: angles agree to 1e-8 rad, d-hat (O(10) N m) to 1e-6."""
    dob = ClassicalDOB(order=order)
    run = PaperRun(scenario)
    times = np.linspace(0.0, 1.0, 201)
    tol = {"rtol": 1e-10, "atol": 1e-12}
    q, d_hat, xc = run_error_form(run, dob, times, **tol)
    rhs, f_hat = _physical_dob(dob)
    q_ref, d_ref, x_ref, w_ref = run_physical(run, np.zeros(2 * order), rhs, f_hat, times, **tol)
    np.testing.assert_allclose(q, q_ref, atol=1e-8)
    np.testing.assert_allclose(d_hat, d_ref, atol=1e-6)
    assert np.max(np.abs(d_ref[100:])) > 1.0  # the observer does work (tau_d ~ 10 N m)
    # the physical state (z_1, x_2, ...), z_1 = x_1 - omega_q q' (O(1e3): 1e-5 absolute)
    x_ref = x_ref.reshape(len(times), 2, order).copy()
    x_ref[:, :, 0] -= dob.omega_q * w_ref
    np.testing.assert_allclose(xc.reshape(len(times), 2, order), x_ref, atol=1e-5)


# --------------------------------------------------------------------- digital
def test_digital_law_converges_to_the_continuous_law(scenario):
    """The sampled-data loop (RK4 between samples, one step: the arm's own rates are < 10
    rad/s, so its error is ~(10 Ts)^4) against the continuous loop (solve_ivp, physical
    coordinates) over 0.2 s (:func:`digital_errors`). The held torque is a delay of about
    Ts / 2, so the angle error is first order in Ts: with zoh it halves from Ts = 2e-4 to
    1e-4 (ratio in [0.4, 0.6]; measured 0.43) and is below 3 Ts rad (measured 1.5 Ts over the
    initial transient); tustin differs from zoh by another O(Ts)."""
    dob = ClassicalDOB()
    errors = digital_errors(scenario, dob, _physical_dob(dob))
    assert 0.4 < errors["zoh", 1e-4] / errors["zoh", 2e-4] < 0.6
    assert errors["zoh", 1e-4] < 3e-4
    assert errors["tustin", 1e-4] < 3e-4


def test_digital_law_saturates_consistently(scenario):
    """With torque limits (15 N m: the initial transient needs ~23) the commanded u is sat(tau),
    and tustin (a feedthrough: tau solves tau = a + D sat(tau)) and zoh, at Ts = 1e-4, stay
    within the first-order distance of the unsaturated case (3 Ts rad) of each other."""
    dob, Ts, t_final = ClassicalDOB(), 1e-4, 0.1
    run = PaperRun(scenario)
    limits = (15.0, 15.0)
    runs = {}
    for method in ("zoh", "tustin"):
        law = dob.digital_law(digital_context(scenario, Ts, t_final, method, limits))
        commanded = []

        def recording(k, q, w, law=law, commanded=commanded):
            tau, u = law(k, q, w)
            commanded.append((tau, u))
            return tau, u

        runs[method] = sampled_data_run(run, recording, Ts, t_final, substeps=1)
        tau, u = (np.array(x) for x in zip(*commanded, strict=True))
        np.testing.assert_array_equal(u, np.clip(tau, -15.0, 15.0))
        assert np.any(np.abs(tau) > 15.0)  # the limits are active
    assert np.max(np.abs(runs["zoh"] - runs["tustin"])) < 3 * Ts


@pytest.mark.parametrize("method", ["zoh", "tustin"])
def test_digital_blocks_against_c2d(method):
    """Closed-loop eigenvalues of the sampled arm, the blocks and python-control's c2d of
    linear_system (zoh / bilinear) with the same static law (:func:`digital_poles`). The
    matrices agree to rounding (1e-12 relative on O(1) entries); eigenvalues near z =
    exp(-omega_q Ts) of multiplicity r = 2 are sqrt-conditioned: 1e-6."""
    z, z_ref = digital_poles(ClassicalDOB(), method, 2e-4)
    np.testing.assert_allclose(z, z_ref, rtol=1e-6)
    assert np.max(np.abs(z)) < 1  # stable at 5 kHz


def test_simulate_matches_the_physical_loop(scenario):
    """imdob.simulation.simulate (the generic loop built from error_form, its own Jacobian,
    rtol 1e-8) against the physical solve_ivp (rtol 1e-10) on the paper scenario over 1 s:
    angles agree to 3e-9 rad (measured), asserted at 1e-7 (10 x rtol on O(1) angles); the
    reported observer states (z_1 = x_1 - omega_q q', x_2, ...) to 1e-5 relative to their
    size."""
    result, q, x, w = simulate_against_physical(scenario, "dob", _physical_dob)
    np.testing.assert_allclose(result.q, q.T, atol=1e-7)
    x = x.copy()
    x[:, :, 0] -= result.scenario.observer("dob").omega_q * w
    assert_close(result.states["x"], x.transpose(1, 2, 0), 1e-5)
