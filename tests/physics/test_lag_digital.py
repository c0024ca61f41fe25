"""The plant side of the sampled-data loop: actuator lag (exact between samples), friction and
MuJoCo as the engine, against references written here."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from imdob.digital.simulate import simulate_digital
from imdob.plant.friction import ActuatorLag, JointFriction
from imdob.scenario.digital import DigitalSettings
from imdob.scenario.model import load_scenario, signals_at

PAPER = load_scenario()
LAG = ActuatorLag((0.004, 0.002))
FRICTION = JointFriction(viscous=(0.3, 0.1), coulomb=(0.5, 0.2), smoothing_velocity=0.05)
needs_mujoco = pytest.mark.skipif(
    importlib.util.find_spec("mujoco") is None,
    reason='MuJoCo is not installed (pip install "imdob[physics]")',
)


def test_lagged_samples_match_a_dop853_integration_of_arm_and_lag():
    """Chen's observer at 1 kHz behind the lag, with friction, 0.5 s. Each sample is replayed
    from the run's ``(q_k, q'_k)`` under its held ``u_k``: DOP853 (rtol 1e-12) on ``(q, q',
    tau_a)`` with ``tau_a' = (u_k - tau_a) / T_a`` written here, ``tau_a(0) = u_0``. RK4 with
    4 steps per sample has a local error ~ (h / T_a)^5 / 120 times the torque step's effect,
    ~ 1e-10 rad here; 1e-9 rad allows for the stiffer friction near rest."""
    scenario = PAPER.replace(actuator=LAG, friction=FRICTION)
    T = 1e-3
    run = simulate_digital(
        scenario, DigitalSettings(sample_period=T), "chen", t_final=0.5, substeps=4
    )
    assert run.status == 0
    arm = scenario.arm("actual").rigid
    b, fc = np.asarray(FRICTION.viscous), np.asarray(FRICTION.coulomb)
    rate = 1.0 / np.asarray(LAG.time_constant)

    def f(t, x, u):
        q, dq, tau_a = x[:2], x[2:4], x[4:]
        tau_d = signals_at(scenario.disturbance, np.array([t]))[:, 0]
        tau_f = b * dq + fc * np.tanh(dq / 0.05)
        ddq = np.linalg.solve(arm.inertia(q), tau_a + tau_d - arm.bias(q, dq) - tau_f)
        return np.concatenate([dq, ddq, rate * (u - tau_a)])

    applied = run.u[:, 0]
    worst = 0.0
    for k in range(run.t.size - 1):
        x0 = np.concatenate([run.q[:, k], run.dq[:, k], applied])
        sol = solve_ivp(
            f, (k * T, (k + 1) * T), x0, "DOP853", args=(run.u[:, k],), rtol=1e-12, atol=1e-14
        )
        worst = max(worst, np.max(np.abs(sol.y[:2, -1] - run.q[:, k + 1])))
        applied = sol.y[4:, -1]
    assert worst < 1e-9
    # the lag is seen: without it Chen's observer (c as in the paper) diverges at 1 kHz
    plain = simulate_digital(
        PAPER.replace(friction=FRICTION),
        DigitalSettings(sample_period=T),
        "chen",
        t_final=0.5,
        substeps=4,
    )
    assert plain.outcome == "diverged" and plain.t_failure < 0.05


def test_the_lag_effect_vanishes_linearly_with_its_time_constant():
    """``T_a = 1e-4`` and ``5e-5 s`` at 1 kHz (default substeps: 10 and 20, steps of ``T_a``),
    each against the run without lag at the same steps: the applied torque trails the command
    by about ``T_a u'``, so the angle difference is first order in ``T_a``: it halves (within
    10 %, the second-order term ``~T_a^2`` is 1e-4 of the first here)."""
    settings = DigitalSettings(sample_period=1e-3)
    differences = []
    for tau in (1e-4, 5e-5):
        lagged = simulate_digital(
            PAPER.replace(actuator=ActuatorLag((tau, tau))), settings, "ct", t_final=0.5
        )
        plain = simulate_digital(
            PAPER, settings, "ct", t_final=0.5, substeps=lagged.substeps, generic=True
        )
        assert lagged.substeps == round(1e-3 / tau)
        differences.append(np.max(np.abs(lagged.q - plain.q)))
    assert 1.8 < differences[0] / differences[1] < 2.2


@needs_mujoco
def test_frictionless_mujoco_run_agrees_with_imdobs_sampled_data_run():
    """The paper's arm (URDF from its links) in MuJoCo, computed torque at 1 kHz, 1 s, against
    imdob's RK4 of the same arm (10 steps per sample, converged to ~1e-12 rad). MuJoCo's
    ``implicitfast`` is first order and holds the disturbance over each of its steps (also
    first order): the difference must halve with MuJoCo's step (ratio 2 +- 10 %), and at the
    default 10 steps (1e-4 s) it is below 1.5e-4 rad (measured 8.6e-5), 1/100 of the tracking
    error."""
    settings = DigitalSettings(sample_period=1e-3)
    on_imdob = simulate_digital(PAPER, settings, "ct", t_final=1.0, substeps=10)
    mujoco = PAPER.replace(engine="mujoco")
    runs = [simulate_digital(mujoco, settings, "ct", t_final=1.0, substeps=k) for k in (None, 20)]
    assert all(r.status == 0 for r in (on_imdob, *runs))
    assert runs[0].substeps == 10 and "time step 0.0001 s" in runs[0].engine
    assert "MuJoCo" in runs[0].engine and "implicitfast" in runs[0].engine
    assert runs[0].to_dict()["engine"] == runs[0].engine and on_imdob.engine is None
    assert "engine" not in on_imdob.to_dict()
    coarse, fine = (np.max(np.abs(r.q - on_imdob.q)) for r in runs)
    assert coarse < 1.5e-4
    assert 1.8 < coarse / fine < 2.2
