"""The extended-state observer plug-in (imdob.observer.eso) against independent constructions."""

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
    digital_errors,
    digital_poles,
    error_response_from_terms,
    paper_loop,
    run_error_form,
    run_physical,
    simulate_against_physical,
)

from imdob.errors import InputError
from imdob.observer import OBSERVERS, ClassicalDOB, ExtendedStateObserver
from imdob.scenario.model import load_scenario
from imdob.simulation.simulate import simulate


@pytest.fixture(scope="module")
def scenario():
    return load_scenario()


def q_eso_reference(order: int, w: float, complement: bool = False) -> control.TransferFunction:
    """``Q_eso = 1 - s^r (s^2 + l_1 s + l_2) / (s + w)^(r+2)`` as one control.tf (docs/theory.md,
    section 13), the gains from the expanded ``(s + w)^(r+2)`` (numpy's polynomial product);
    with ``complement`` the tf of ``1 - Q_eso`` itself."""
    P = np.poly(-w * np.ones(order + 2))  # (s + w)^(r+2), coefficients high to low
    part = np.zeros(order + 3)
    part[:3] = P[:3]  # s^r (s^2 + l_1 s + l_2)
    return control.tf(part if complement else P - part, P)


# --------------------------------------------------------------------- parameters
def test_registered_last_with_paper_defaults():
    assert OBSERVERS.names == ("proposed", "chen", "dob", "eso")
    eso = ExtendedStateObserver.from_table({}, "observer.eso", CONTEXT)
    assert eso == ExtendedStateObserver(1000.0, 1)
    assert ExtendedStateObserver.from_table(eso.to_table(), "observer.eso", CONTEXT) == eso
    assert ExtendedStateObserver.from_table(
        {"omega_o": "2e3", "order": 2}, "observer.eso", CONTEXT
    ) == ExtendedStateObserver(2000.0, 2)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"omega_o": -5}, r"observer\.eso\.omega_o must be > 0, got -5"),
        ({"order": 0}, r"observer\.eso\.order must be in 1\.\.6, got 0"),
        ({"order": "2"}, r"observer\.eso\.order must be an integer, got '2'"),
        ({"omega_q": 1.0}, r"observer\.eso\.omega_q must be one of omega_o, order"),
    ],
)
def test_table_errors_are_one_line(table, message):
    with pytest.raises(InputError, match=message) as err:
        ExtendedStateObserver.from_table(table, "observer.eso", CONTEXT)
    assert "\n" not in str(err.value)


def test_gains_place_every_observer_pole_at_minus_omega_o():
    """The error dynamics ``A - L C`` (companion form) have the characteristic polynomial
    ``(s + w)^(r+2)``: compared through its coefficients (numpy.poly of the matrix), 1e-9
    relative on coefficients up to w^(r+2)."""
    for order in (1, 2, 3):
        eso = ExtendedStateObserver(300.0, order)
        A = eso.chain().A
        np.testing.assert_allclose(np.poly(A), np.poly(-300.0 * np.ones(order + 2)), rtol=1e-9)
        assert eso.gains()[0] == (order + 2) * 300.0


# --------------------------------------------------------------------- linear
@pytest.mark.parametrize("order", [1, 2, 3])
def test_q_eso_matches_the_derived_formula(order):
    """filter_pair against the closed formula of docs/theory.md, section 13, as a control.tf;
    the tf's expanded coefficients lose ~1e-12 relative at these points (no cancellation
    beyond a few digits at |s| <= 3 w): 1e-9."""
    w = 1000.0
    eso = ExtendedStateObserver(w, order)
    q, a = eso.filter_pair(POINTS)
    ref = q_eso_reference(order, w)(POINTS)
    np.testing.assert_allclose(q, ref, rtol=1e-9)
    np.testing.assert_allclose(a, q_eso_reference(order, w, True)(POINTS), rtol=1e-9)
    # the zero of 1 - Q_eso at s = 0 is exact and of order r
    small = eso.filter_pair(np.array([0.0, 1e-3j, 2e-3j]))[1]
    assert small[0] == 0
    assert abs(small[2] / small[1]) == pytest.approx(2.0**order, rel=1e-6)


def test_third_order_eso_is_the_third_order_dob():
    """``Q_eso`` with ``r = 1`` is ``(w / (s + w))^3``: the classical DOB of order 3 (the terms
    ``k >= 3`` of the binomial sum leave ``p^3``); equal to rounding (1e-14)."""
    loop = paper_loop()
    eso_terms = ExtendedStateObserver(700.0, 1).frequency_terms(loop, POINTS, maps=True)
    dob_terms = ClassicalDOB(700.0, 3).frequency_terms(loop, POINTS, maps=True)
    for key in ("a", "h2", "B", "Q", "one_minus_Q", "residual"):
        np.testing.assert_allclose(eso_terms[key], dob_terms[key], rtol=1e-13, atol=1e-300)


@pytest.mark.parametrize("order", [1, 2])
def test_frequency_terms_equal_the_linear_system(order):
    """``(I + G_tau)^-1 = B / a`` and ``(I + G_tau)^-1 G_w s = h2 s^2 / a``
    (:func:`check_terms_against_linear_system`). The companion matrix has entries up to
    w^(r+2) = 1e9..1e12 at w = 1000, so rounding reaches 1e-10 relative on O(1) results:
    1e-7."""
    check_terms_against_linear_system(
        ExtendedStateObserver(1000.0, order), paper_loop(), POINTS, 1e-7
    )


@pytest.mark.parametrize("joint", [0, 1])
def test_siso_loop_against_python_control(joint):
    """e / tau_d and the closed-loop poles of a SISO joint against the python-control
    interconnection with ``Q_eso`` as a tf of the derived formula (1e-8: state-space
    evaluations at ~1e-12). The poles near -omega_o have multiplicity r + 2 = 3 split only by
    m != m-bar (cube-root conditioned: eps^(1/3) ~ 6e-6 relative): 1e-4."""
    eso = ExtendedStateObserver()
    q_filter = q_eso_reference(eso.order, eso.omega_o)
    poles = check_siso_loop(eso, q_filter, joint, rtol=1e-8, pole_rtol=1e-4)
    assert poles.real.max() < -4.9  # the outer loop's -5 +- 4.47j, barely moved


def test_steady_state_rejects_polynomials_not_sinusoids(scenario):
    """``e / tau_d = 0`` at s = 0 exactly (order r >= 1) but not at 2 rad/s, where the
    proposed observer is exactly 0; a higher order r attenuates 2 rad/s more (|1 - Q| ~ (2 /
    w)^r)."""
    loop = paper_loop(scenario)
    depth = {}
    for order in (1, 2):
        e = error_response_from_terms(ExtendedStateObserver(order=order), loop, np.array([0j, 2j]))
        assert np.all(e[0] == 0)
        depth[order] = np.linalg.norm(e[1], 2)
    assert depth[1] > 1e-5 and depth[2] > 0
    assert depth[2] < depth[1] / 100
    proposed = error_response_from_terms(scenario.observer("proposed"), loop, np.array([2j]))
    assert np.all(proposed == 0)


# --------------------------------------------------------------------- nonlinear
def _physical_eso(eso: ExtendedStateObserver):
    """The ESO of the module docstring, written out in ``(eps, xi_2, ...)``, ``eps = q-hat -
    q``: ``eps' = xi_2 - l_1 eps - q'``, ``xi_2' = xi_3 + u - l_2 eps``, ..., ``xi_(r+2)' =
    -l_(r+2) eps`` (the angle coordinates ``q-hat`` cannot be integrated at gains up to 1e12:
    the innovation would be the difference of two angles)."""
    R = eso.order + 2
    gains = [comb(R, k) * eso.omega_o**k for k in range(1, R + 1)]

    def rhs(x, q, dq, acc, u):
        x = x.reshape(-1, R)
        eps = x[:, 0]
        dx = np.empty_like(x)
        for j in range(R):
            nxt = x[:, j + 1] if j + 1 < R else 0.0
            dx[:, j] = nxt - gains[j] * eps + (u if j == 1 else 0.0) - (dq if j == 0 else 0.0)
        return dx.ravel()

    return rhs, lambda x, q, dq: x.reshape(-1, R)[:, 2]


@pytest.mark.parametrize("order", [1, 2])
def test_error_form_against_a_physical_solve_ivp(scenario, order):
    """The loop the ErrorForm implies against the ESO's own equations on the paper arm over 1
    s, both at rtol 1e-10: angles to 1e-8 rad, d-hat and the physical state to 1e-6 relative
    to their size (f-hat' reaches ~1e3)."""
    eso = ExtendedStateObserver(order=order)
    run = PaperRun(scenario)
    times = np.linspace(0.0, 1.0, 201)
    tol = {"rtol": 1e-10, "atol": 1e-12}
    q, d_hat, xc = run_error_form(run, eso, times, **tol)
    rhs, f_hat = _physical_eso(eso)
    q0, w0 = run.initial()
    x0 = eso.rest_state(q0, w0).ravel()
    assert x0.tolist() == [0.0, w0[0]] + [0.0] * order + [0.0, w0[1]] + [0.0] * order
    q_ref, d_ref, x_ref, _ = run_physical(run, x0, rhs, f_hat, times, **tol)
    np.testing.assert_allclose(q, q_ref, atol=1e-8)
    np.testing.assert_allclose(d_hat, d_ref, atol=1e-6)
    assert np.max(np.abs(d_ref[100:])) > 1.0
    assert_close(xc, x_ref, 1e-6)


# --------------------------------------------------------------------- digital
def test_digital_law_converges_to_the_continuous_law(scenario):
    """As for the DOB (:func:`digital_errors`): the zoh law at Ts = 2e-4 and 1e-4 against the
    continuous loop over 0.2 s; first order in Ts (ratio in [0.4, 0.6]), below 3 Ts rad;
    tustin within 3 Ts too."""
    eso = ExtendedStateObserver()
    errors = digital_errors(scenario, eso, _physical_eso(eso))
    assert 0.4 < errors["zoh", 1e-4] / errors["zoh", 2e-4] < 0.6
    assert errors["zoh", 1e-4] < 3e-4
    assert errors["tustin", 1e-4] < 3e-4


@pytest.mark.parametrize("method", ["zoh", "tustin"])
def test_digital_blocks_against_c2d(method):
    """Closed-loop eigenvalues of the sampled arm with the blocks, against python-control's c2d
    (zoh / bilinear) of linear_system with the same static law (:func:`digital_poles`).
    Eigenvalues near exp(-omega_o Ts) of multiplicity 3 are cube-root conditioned: 1e-4. The
    outer loop's pair stays near -5 +- 4.47j (the angle-form ESO sampled with q held would
    move it to -3.3 here)."""
    Ts = 2e-4
    z, z_ref = digital_poles(ExtendedStateObserver(), method, Ts)
    np.testing.assert_allclose(z, z_ref, rtol=1e-4)
    slow = np.log(z[np.abs(z) > 0.99]) / Ts
    assert np.all(np.abs(slow.real + 5.0) < 0.1)


def test_simulate_matches_the_physical_loop(scenario):
    """imdob.simulation.simulate (the generic loop built from error_form, its own Jacobian,
    rtol 1e-8) against the physical solve_ivp (rtol 1e-10) on the paper scenario over 1 s:
    angles agree to 3e-9 rad (measured), asserted at 1e-7 (10 x rtol on O(1) angles); the
    reported observer states to 1e-5 relative to their size."""
    result, q, x, _ = simulate_against_physical(scenario, "eso", _physical_eso)
    np.testing.assert_allclose(result.q, q.T, atol=1e-7)
    assert_close(result.states["xi"], x.transpose(1, 2, 0), 1e-5)


def test_third_order_eso_and_dob_run_alike_on_the_arm(scenario):
    """On the nonlinear arm the ESO with r = 1 and the DOB with r = 3 filter f = q'' - u through
    the same LTI map (p^3) from equivalent initial states (docs/theory.md, section 13.2): the
    simulated angles agree to the integrators' tolerance (rtol 1e-8: 1e-7 rad)."""
    sc = scenario.replace(t_final=1.0, samples=101)
    eso = simulate(sc, controller=ExtendedStateObserver(1000.0, 1))
    dob = simulate(sc, controller=ClassicalDOB(1000.0, 3))
    np.testing.assert_allclose(eso.q, dob.q, atol=1e-7)
    np.testing.assert_allclose(eso.tau, dob.tau, atol=1e-4 * np.max(np.abs(dob.tau)))
