"""Actuator lag (and friction) in the continuous closed loop, against references written here."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from imdob.plant.friction import ActuatorLag, JointFriction
from imdob.scenario.model import load_scenario, signals_at
from imdob.simulation.generic_loop import GenericClosedLoop
from imdob.simulation.simulate import simulate

PAPER = load_scenario().replace(t_final=2.0, samples=2001)
LAG = ActuatorLag((0.004, 0.002))
FRICTION = JointFriction(viscous=(0.3, 0.1), coulomb=(0.5, 0.2), smoothing_velocity=0.05)


def _physical_ct(scenario, lag, friction):
    """Computed torque, the lag and the friction in ``(q, q', tau_a)``: an independent
    right-hand side (the arms' ``M`` and ``N``, the rest written out here)."""
    model, rigid = scenario.arm("nominal"), scenario.arm("actual").rigid
    tau_c = 1.0 / np.asarray(lag.time_constant)
    b, fc, vs = (np.asarray(v) for v in (friction.viscous, friction.coulomb, (0.05, 0.05)))
    n = 2

    def torque(t, q, dq):
        qd, dqd, ddqd = (signals_at(scenario.reference, np.array([t]), k)[:, 0] for k in range(3))
        v = ddqd + scenario.kp * (qd - q) + scenario.kd * (dqd - dq)
        return model.inertia(q) @ v + model.bias(q, dq)

    def f(t, x):
        q, dq, tau_a = x[:n], x[n : 2 * n], x[2 * n :]
        tau_d = signals_at(scenario.disturbance, np.array([t]))[:, 0]
        tau_f = b * dq + fc * np.tanh(dq / vs)
        ddq = np.linalg.solve(rigid.inertia(q), tau_a + tau_d - rigid.bias(q, dq) - tau_f)
        return np.concatenate([dq, ddq, tau_c * (torque(t, q, dq) - tau_a)])

    return f, torque


def test_computed_torque_with_lag_and_friction_matches_a_physical_rhs():
    """``ct`` behind a 4 ms / 2 ms lag on the paper's arm with friction, 2 s: the simulator
    (LSODA, rtol 1e-8, atol 1e-10 in error coordinates) against DOP853 at rtol 1e-11 in
    physical ones. Both integrate the same ODE; 1e-7 rad is about 100 times the simulator's
    own tolerance-driven error over 2 s on errors of order 1e-2 rad."""
    scenario = PAPER.replace(actuator=LAG, friction=FRICTION)
    run = simulate(scenario, "ct")
    assert run.status == 0
    f, torque = _physical_ct(scenario, LAG, FRICTION)
    q0, dq0 = np.array(scenario.q0), np.array(scenario.dq0)
    x0 = np.concatenate([q0, dq0, torque(0.0, q0, dq0)])
    ref = solve_ivp(f, (0, 2.0), x0, method="DOP853", t_eval=run.t, rtol=1e-11, atol=1e-12)
    assert np.max(np.abs(run.q - ref.y[:2])) < 1e-7
    assert np.max(np.abs(run.states["tau_a"] - ref.y[4:])) < 1e-5  # N m, torques ~ 10 N m
    # and the lag changed the run: the same without it differs by far more
    plain = simulate(PAPER.replace(friction=FRICTION), "ct")
    assert np.max(np.abs(plain.q - run.q)) > 1e-4


@pytest.mark.parametrize("name", ["proposed", "chen"])
def test_lagged_jacobian_is_the_derivative_of_the_rhs(name):
    """Central differences, step 1e-6 on states of order 0.1: truncation ~1e-12 times the
    third derivative, rounding ~eps |f| / h ~ 1e-7 relative to the largest entry."""
    scenario = PAPER.replace(actuator=LAG)
    loop = GenericClosedLoop(
        scenario.arm("actual"),
        scenario.observer(name),
        scenario.arm("nominal"),
        scenario.kp,
        scenario.kd,
        scenario.reference,
        scenario.disturbance,
        actuator=LAG,
    )
    assert loop.n_states == 4 + loop.n_obs + 2
    rng = np.random.default_rng(3)
    y = loop.initial_state(np.array(scenario.q0), np.array(scenario.dq0))
    y = y + rng.standard_normal(y.size) * 0.05
    J = loop.jacobian(0.3, y)
    h = 1e-6
    numeric = np.column_stack(
        [(loop.rhs(0.3, y + h * e) - loop.rhs(0.3, y - h * e)) / (2 * h) for e in np.eye(y.size)]
    )
    assert np.allclose(J, numeric, rtol=1e-5, atol=1e-5 * np.max(np.abs(J)))


def test_a_vanishing_lag_gives_the_loop_without_it():
    """``T_a = 1e-7 s`` on the proposed controller (sigma 0.1): the applied torque trails the
    command by about ``T_a tau'`` (``tau'`` up to ~6e3 N m/s in the first millisecond), which
    moves the angles by far less than 1e-7 rad."""
    base = PAPER.replace_observer("proposed", sigma=0.1)
    lagged = simulate(base.replace(actuator=ActuatorLag((1e-7, 1e-7))), "proposed")
    plain = simulate(base, "proposed")
    assert lagged.status == plain.status == 0
    assert np.max(np.abs(lagged.q - plain.q)) < 1e-7
    rate = np.max(np.abs(np.diff(lagged.tau, axis=1)), axis=1) / (lagged.t[1] - lagged.t[0])
    trail = np.max(np.abs(lagged.states["tau_a"] - lagged.tau), axis=1)
    assert np.all(trail < 2 * 1e-7 * rate)  # 2: the grid's finite difference underestimates
