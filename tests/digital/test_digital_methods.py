"""Discretizations and the controller algebra against independent references.

``Discretization.lti`` against python-control's ``c2d``; the low-pass two-phase form against
``c2d`` of ``x' = (S / Ts)(u - x)``; the closed-form 2 x 2 matrices against SciPy's ``expm`` and
``inv``; the conditioning (Hanus) form of the internal-model block against the observer form
``tau = r + Q_d sat(tau)`` solved directly.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from scipy.linalg import expm

from imdob.digital.methods import DISCRETIZATIONS, exp_negative_2x2
from imdob.observer.filter import InternalModel
from imdob.observer.internal_model import internal_model_controller
from imdob.observer.saturation import solve_saturated
from imdob.scenario.digital import METHODS

C2D = {"zoh": "zoh", "tustin": "bilinear", "euler": "euler"}
RNG = np.random.default_rng(11)


def test_every_scenario_method_has_a_discretization():
    assert tuple(DISCRETIZATIONS) == tuple(METHODS) == ("zoh", "tustin", "euler")


@pytest.mark.parametrize("method", list(DISCRETIZATIONS))
def test_lti_is_python_control_c2d(method):
    im = InternalModel.design([0, 2, 3, 5], sigma=0.05)
    A, B, C, D = internal_model_controller(im)
    T = 7e-4
    mine = DISCRETIZATIONS[method].lti(A, B, C, D, T)
    ref = control.c2d(control.ss(A, B, C, D), T, C2D[method])
    # the same realization is not promised: compare the transfer function on the unit circle
    for z in np.exp(1j * np.array([0.01, 0.3, 1.0, 2.5])):
        h = mine[2] @ np.linalg.solve(z * np.eye(len(A)) - mine[0], mine[1]) + mine[3]
        assert h[0, 0] == pytest.approx(ref(z)[0, 0] if ref(z).ndim else ref(z), rel=1e-9)
    if method != "tustin":  # zoh and euler keep the state coordinates
        for a, b in zip(mine, (ref.A, ref.B, ref.C, ref.D), strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-14)


def random_rates() -> list[np.ndarray]:
    """2 x 2 rate matrices: symmetric, non-symmetric with complex eigenvalues, repeated
    eigenvalues, well separated (large), tiny."""
    M = RNG.standard_normal((2, 2))
    return [
        M @ M.T + 0.1 * np.eye(2),
        np.array([[1.0, 2.0], [-1.5, 0.7]]),
        np.array([[0.8, 0.0], [0.0, 0.8]]),
        np.array([[0.8, 1e-9], [0.0, 0.8]]),
        np.array([[40.0, 3.0], [2.0, 0.5]]),
        np.array([[1e-7, 2e-8], [1e-8, 3e-7]]),
        np.diag([1000.0, 0.01]),
    ]


@pytest.mark.parametrize("method", list(DISCRETIZATIONS))
def test_lowpass_is_c2d_of_the_first_order_block(method):
    T = 1e-3
    disc = DISCRETIZATIONS[method]
    M = RNG.standard_normal((3, 3))
    for S in [*random_rates()[:5], M @ M.T + np.eye(3), np.array([[0.3]])]:
        psi, phi = disc.lowpass(S)
        # two-phase form as a system: A = Phi Psi, B = I - Phi Psi, C = Psi, D = I - Psi
        eye = np.eye(len(S))
        A, B, C, D = phi @ psi, eye - phi @ psi, psi, eye - psi
        ref = control.c2d(control.ss(-S / T, S / T, eye, 0 * eye), T, C2D[method])
        for z in np.exp(1j * np.array([0.02, 0.7, 2.0])):
            mine = C @ np.linalg.solve(z * eye - A, B) + D
            np.testing.assert_allclose(mine, ref(z), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("method", list(DISCRETIZATIONS))
def test_closed_form_2x2_matches_the_matrix_functions(method):
    disc = DISCRETIZATIONS[method]
    for S in random_rates():
        psi, phi = disc.lowpass_2x2(*S.ravel())
        eye = np.eye(2)
        psi_ref = {"tustin": np.linalg.inv(eye + S / 2)}.get(method, eye)
        phi_ref = {"zoh": expm(-S), "tustin": eye - S / 2, "euler": eye - S}[method]
        np.testing.assert_allclose(np.reshape(psi, (2, 2)), psi_ref, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(np.reshape(phi, (2, 2)), phi_ref, rtol=1e-12, atol=1e-15)


def test_exp_negative_2x2_does_not_overflow():
    a = exp_negative_2x2(1000.0, 0.0, 0.0, 1e-3)
    assert a == pytest.approx((0.0, 0.0, 0.0, np.exp(-1e-3)), abs=1e-15)


def test_conditioning_form_is_the_observer_form_with_the_saturated_torque():
    """eta+ = Ad eta + Bd (r + (sat(tau) - tau) / Dd), tau = Cd eta + Dd r, against the
    observer form tau_Q = r + Q_d sat(tau_Q) with Q_d = 1 - 1 / C_d solved as an equation."""
    im = InternalModel.design([0, 2, 3, 5], sigma=0.1)
    for method in DISCRETIZATIONS:
        Ad, Bd, Cd, Dd = DISCRETIZATIONS[method].lti(*internal_model_controller(im), 1e-3)
        d = float(Dd[0, 0])
        # Q_d = 1 - 1 / C_d: (Ad - Bd Cd / d, Bd / d, Cd / d, 1 - 1 / d)
        Aq, Bq, Cq, Dq = Ad - Bd @ Cd / d, Bd / d, Cd / d, 1 - 1 / d
        for _ in range(20):
            eta = RNG.standard_normal(im.nu) * 5
            r = float(RNG.standard_normal() * 20)
            limit = 3.0
            tau = float(Cd[0] @ eta) + d * r
            u = float(np.clip(tau, -limit, limit))
            hanus = Ad @ eta + Bd[:, 0] * (r + (u - tau) / d)
            tau_q = float(solve_saturated([r + float(Cq[0] @ eta)], np.array([[Dq]]), [limit])[0])
            u_q = float(np.clip(tau_q, -limit, limit))
            assert u_q == pytest.approx(u, rel=1e-12, abs=1e-12)
            np.testing.assert_allclose(hanus, Aq @ eta + Bq[:, 0] * u_q, rtol=1e-9, atol=1e-9)


def test_solve_saturated_solves_the_equation():
    for _ in range(50):
        D = RNG.uniform(-0.4, 0.4, (2, 2))
        a = RNG.standard_normal(2) * 10
        limits = np.array([3.0, 5.0])
        tau = solve_saturated(a, D, limits)
        np.testing.assert_allclose(tau, a + D @ np.clip(tau, -limits, limits), atol=1e-12)
