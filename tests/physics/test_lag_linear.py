"""The actuator lag in the linear loop (closed-loop matrices and poles) and in the sampled
loop (spectral radius), against python-control interconnections and closed forms."""

from __future__ import annotations

from dataclasses import replace

import control
import numpy as np
import pytest

from imdob.digital.linear import DigitalLoop
from imdob.loop.linear import LinearLoop
from imdob.loop.poles import closed_loop_poles
from imdob.plant.friction import ActuatorLag
from imdob.scenario.model import load_scenario

PAPER = load_scenario().replace_observer("proposed", sigma=0.1)
LAG = (0.004, 0.002)


def _sorted(p):
    p = np.asarray(p, dtype=complex)
    return p[np.lexsort((p.imag, p.real))]


def _python_control_loop(loop: LinearLoop, name: str) -> control.StateSpace:
    """Plant ``M q'' = a + tau_d``, ``control.tf(1, [T_a, 1])`` per joint from ``tau`` to ``a``,
    the observer's state-space form and ``tau = M-bar (-kp q - kd q') - d-hat``, joined by
    ``control.interconnect``: input ``tau_d``, output ``e = -q``."""
    n = loop.n
    M_inv = np.linalg.inv(loop.M)
    zero, eye = np.zeros((n, n)), np.eye(n)
    plant = control.ss(
        np.block([[zero, eye], [zero, zero]]),
        np.vstack([np.zeros((n, 2 * n)), np.hstack([M_inv, M_inv])]),
        np.eye(2 * n),
        np.zeros((2 * n, 2 * n)),
        inputs=[f"a{i}" for i in range(n)] + [f"d_in{i}" for i in range(n)],
        outputs=[f"q{i}" for i in range(n)] + [f"w{i}" for i in range(n)],
        name="plant",
    )
    lags = [
        control.tf2ss(control.tf(1, [t, 1]), inputs=f"tau{i}", outputs=f"a{i}", name=f"lag{i}")
        for i, t in enumerate(loop.lag)
    ]
    system = loop.observer(name).linear_system(loop)
    observer = control.ss(
        system.A,
        system.B,
        system.C,
        system.D,
        inputs=[f"w{i}" for i in range(n)] + [f"tau{i}" for i in range(n)],
        outputs=[f"d{i}" for i in range(n)],
        name="observer",
    )
    law = control.ss(
        np.zeros((0, 0)),
        np.zeros((0, 3 * n)),
        np.zeros((n, 0)),
        np.hstack([-loop.kp * loop.M_bar, -loop.kd * loop.M_bar, -eye]),
        inputs=[f"q{i}" for i in range(n)]
        + [f"w{i}" for i in range(n)]
        + [f"d{i}" for i in range(n)],
        outputs=[f"tau{i}" for i in range(n)],
        name="law",
    )
    negate = control.ss(
        np.zeros((0, 0)),
        np.zeros((0, n)),
        np.zeros((n, 0)),
        -eye,
        inputs=[f"q{i}" for i in range(n)],
        outputs=[f"e{i}" for i in range(n)],
        name="negate",
    )
    return control.interconnect(
        [plant, *lags, observer, law, negate],
        inputs=[f"d_in{i}" for i in range(n)],
        outputs=[f"e{i}" for i in range(n)],
    )


@pytest.mark.parametrize("name", ["proposed", "chen"])
def test_lagged_poles_match_a_python_control_interconnection(name):
    """The coupled paper arm at q*. Both are eigenvalues of the same loop assembled two ways,
    of matrices with entries up to ~1e4 (1/sigma mu / m): 1e-9 relative to the largest pole."""
    loop = LinearLoop.from_scenario(PAPER.replace(actuator=ActuatorLag(LAG)))
    assert loop.lag == LAG and loop.to_dict()["lag"] == list(LAG)
    ours = closed_loop_poles(loop, name)
    reference = np.linalg.eigvals(_python_control_loop(loop, name).A)
    assert (
        ours.poles.size
        == reference.size
        == 4 + 2 + loop.observer(name).linear_system(loop).A.shape[0]
    )
    scale = np.max(np.abs(reference))
    assert np.allclose(_sorted(ours.poles), _sorted(reference), rtol=0, atol=1e-9 * scale)


def test_computed_torque_behind_a_lag_has_the_poles_of_its_cubic():
    """One joint, the computed-torque loop behind the lag, sampled at 10 us: ``m T s^3 + m s^2 +
    m-bar (kd s + kp) = 0`` gives the continuous poles; ``z = exp(s Ts)`` the sampled ones, to
    the ZOH's exactness (the plant block is exact; the law reads the state at the samples, so
    ``log z / Ts`` is ``s`` to ``O(Ts |s|^2)``, 1e-3 relative here)."""
    m, m_bar, kp, kd, T = 2.0, 1.5, 45.0, 10.0, 0.01
    loop = LinearLoop.siso(m, m_bar, kp=kp, kd=kd, observers=()).__class__(
        [[m]], [[m_bar]], kp, kd, (), lag=(T,)
    )
    cubic = np.roots([m * T, m, m_bar * kd, m_bar * kp])
    digital = DigitalLoop(loop, 1e-5, controller="ct")
    z = digital.poles()
    assert z.size == 3
    s = np.log(z.astype(complex)) / 1e-5
    assert np.allclose(_sorted(s), _sorted(cubic), rtol=1e-3)
    # and the lag is what made the third pole: without it, two
    assert DigitalLoop(replace(loop, lag=None), 1e-5, controller="ct").poles().size == 2


def test_a_slow_actuator_destabilizes_the_proposed_loop_and_both_verdicts_see_it():
    """The paper's proposed controller at sigma = 0.1: stable behind a 10 ms lag, unstable
    behind 50 ms (measured: max Re p = -3.99 and +7.29 1/s), and the sampled loop at 2 kHz
    agrees (spectral radius 0.99846 and 1.0041; ``exp(7.29 * 5e-4) = 1.0037``)."""
    verdicts = []
    for T in (0.01, 0.05):
        lagged = LinearLoop.from_scenario(PAPER.replace(actuator=ActuatorLag((T, T))))
        verdicts.append((closed_loop_poles(lagged).stable, DigitalLoop(lagged, 5e-4).stable))
    assert verdicts == [(True, True), (False, False)]


@pytest.mark.parametrize("name", ["proposed", "chen"])
def test_lagged_error_response_matches_the_interconnection(name):
    """``e / tau_d`` of :meth:`LinearLoop.response` (factored form, ``M_s = diag(T_a s + 1)
    M``) against the python-control loop's frequency response at 7 frequencies; both are
    solves of well-conditioned 2 x 2 systems at these points: 1e-9 relative."""
    loop = LinearLoop.from_scenario(PAPER.replace(actuator=ActuatorLag(LAG)))
    omega = np.array([0.5, 2.5, 7.0, 30.0, 100.0, 400.0, 2000.0])
    ours = loop.response(1j * omega, name)["e/tau_d"]
    reference = np.moveaxis(_python_control_loop(loop, name)(1j * omega), -1, 0)
    assert np.allclose(ours, reference, rtol=1e-9, atol=1e-9 * np.max(np.abs(reference)))


def test_loop_analysis_verdicts_see_the_lag_and_nyquist_agrees():
    """``imdob loop``'s analysis behind a 50 ms lag: the poles say unstable for the proposed
    controller (test above) and the Nyquist count of ``L_full`` on the lagged maps agrees."""
    from imdob.loop.analysis import loop_analysis

    analysis = loop_analysis(PAPER.replace(actuator=ActuatorLag((0.05, 0.05))))
    assert analysis.stable["proposed"] is False and analysis.stable["chen"] is True
    assert analysis.nyquist_agrees("proposed") and analysis.nyquist_agrees("chen")
