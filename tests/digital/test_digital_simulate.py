"""The sampled-data simulation on the nonlinear 2-link arm and on a URDF arm (3-link planar).

References: the continuous simulation (:func:`imdob.simulation.simulate.simulate`, LSODA at
tight tolerances) as ``Ts -> 0``; the linear prediction of :mod:`imdob.digital.linear` (stable
at 0.8 times the limit, diverging at 1.25 times); SciPy's DOP853 on ``M(q)^-1 (u - N)`` for the
integration between samples; the generic NumPy path against the 2-link float path.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm
from test_digital_linear import DiagonalChen  # the toy plug-in (X = c I)

from imdob.digital.linear import sample_period_limit, with_sigma
from imdob.digital.simulate import (
    FAST_LAWS,
    plant_integration_error,
    simulate_digital,
    true_disturbance,
)
from imdob.errors import InputError, SimulationError
from imdob.loop.linear import LinearLoop
from imdob.observer import OBSERVERS
from imdob.plant.two_link import TwoLinkArm
from imdob.scenario.digital import DigitalSettings
from imdob.scenario.model import load_scenario, signals_at
from imdob.simulation.metrics import DIVERGED
from imdob.simulation.simulate import simulate

PAPER = load_scenario()
SHORT = PAPER.replace(t_final=1.0, samples=1001)


@pytest.mark.parametrize(
    ("controller", "sigma", "method"),
    [
        ("proposed", 0.1, "zoh"),
        ("proposed", 0.1, "tustin"),
        ("chen", None, "euler"),
        ("ct", None, "zoh"),
    ],
)
def test_converges_to_the_continuous_simulation(controller, sigma, method):
    reference = simulate(SHORT, controller, sigma=sigma, rtol=1e-10, atol=1e-12)
    assert reference.success
    errors = []
    for T in (1e-4, 5e-5):
        run = simulate_digital(
            SHORT, DigitalSettings(sample_period=T, method=method), controller, sigma=sigma
        )
        stride = round(1e-3 / T)
        errors.append(float(np.max(np.abs(run.q[:, ::stride] - reference.q))))
    # first order in Ts (the zero-order hold), and small
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.05)
    assert errors[1] < 2e-3


@pytest.mark.parametrize(
    ("method", "delay", "sigma", "t_final"),
    [
        ("zoh", 0, 0.1, 10.0),
        pytest.param("zoh", 1, 0.1, 10.0, marks=pytest.mark.slow),
        pytest.param("tustin", 0, 0.1, 10.0, marks=pytest.mark.slow),
        pytest.param("tustin", 1, 0.1, 10.0, marks=pytest.mark.slow),
        pytest.param("euler", 0, 0.1, 10.0, marks=pytest.mark.slow),
        pytest.param("euler", 1, 0.1, 10.0, marks=pytest.mark.slow),
        pytest.param("zoh", 0, 0.01, 1.0, marks=pytest.mark.slow),
    ],
)
def test_nonlinear_arm_agrees_with_the_predicted_limit(method, delay, sigma, t_final):
    settings = DigitalSettings(method=method, delay=delay)
    loop = with_sigma(LinearLoop.from_scenario(PAPER), sigma)
    limit = sample_period_limit(loop, settings).value
    stable = simulate_digital(
        PAPER,
        dataclasses.replace(settings, sample_period=0.8 * limit),
        sigma=sigma,
        t_final=t_final,
    )
    assert stable.success and np.max(np.abs(stable.e[:, stable.t > t_final / 2])) < 0.02
    unstable = simulate_digital(
        PAPER,
        dataclasses.replace(settings, sample_period=1.25 * limit),
        sigma=sigma,
        t_final=t_final,
    )
    assert unstable.outcome == "diverged" and unstable.t_failure < t_final
    assert unstable.status == DIVERGED and not unstable.success
    assert unstable.message.startswith(f"diverged at t = {unstable.t_failure:.4g} s: ")
    assert unstable.to_dict()["metrics"] is None
    with pytest.raises(SimulationError, match="diverged"):  # as a continuous run: no metrics
        unstable.metrics()


@pytest.mark.slow
def test_chen_with_tustin_agrees_with_the_predicted_limit():
    settings = DigitalSettings(method="tustin")
    limit = sample_period_limit(LinearLoop.from_scenario(PAPER), settings, "chen").value
    for factor, outcome in ((0.8, "finished"), (1.25, "diverged")):
        run = simulate_digital(
            PAPER, dataclasses.replace(settings, sample_period=factor * limit), "chen"
        )
        assert run.outcome == outcome


def test_runge_kutta_steps_against_dop853():
    run = simulate_digital(PAPER, DigitalSettings(), sigma=0.3, t_final=0.2)
    assert run.substeps == 1
    assert plant_integration_error(PAPER, run) < 1e-12


def test_more_substeps_change_nothing_that_matters():
    a = simulate_digital(PAPER, DigitalSettings(), sigma=0.3)
    b = simulate_digital(PAPER, DigitalSettings(), sigma=0.3, substeps=8)
    assert np.max(np.abs(a.q - b.q)) < 1e-10


def test_delay_holds_the_previous_torque_and_starts_at_zero():
    run = simulate_digital(SHORT, DigitalSettings(sample_period=2e-3, delay=1), sigma=0.5)
    np.testing.assert_array_equal(run.u[:, 0], 0.0)
    np.testing.assert_array_equal(run.u[:, 1:], run.tau[:, :-1])


def test_saturation_bounds_the_applied_torque():
    free = simulate_digital(SHORT, DigitalSettings(), sigma=0.3)
    wide = simulate_digital(SHORT, DigitalSettings(torque_limits=(1e3, 1e3)), sigma=0.3)
    np.testing.assert_array_equal(free.u, wide.u)  # limits that never act change nothing
    limits = (30.0, 8.0)
    tight = simulate_digital(SHORT, DigitalSettings(torque_limits=limits), sigma=0.3)
    assert tight.success
    assert np.all(np.abs(tight.u) <= np.array(limits)[:, None])
    assert tight.metrics().saturated_share > 0
    assert tight.metrics().peak_torque[1] == pytest.approx(limits[1])  # joint 2 needs more


def test_noise_is_reproducible_and_quantization_acts():
    noisy = DigitalSettings(angle_noise=1e-5, noise_seed=3)
    a = simulate_digital(SHORT, noisy, sigma=0.3)
    b = simulate_digital(SHORT, noisy, sigma=0.3)
    c = simulate_digital(SHORT, dataclasses.replace(noisy, noise_seed=4), sigma=0.3)
    np.testing.assert_array_equal(a.u, b.u)
    assert np.max(np.abs(a.u - c.u)) > 0
    exact = simulate_digital(SHORT, DigitalSettings(), sigma=0.3)
    coarse = simulate_digital(
        SHORT, DigitalSettings(encoder_resolution=1e-4, velocity="difference"), sigma=0.3
    )
    finer = simulate_digital(
        SHORT, DigitalSettings(encoder_resolution=1e-5, velocity="difference"), sigma=0.3
    )
    noise = [np.sqrt(np.mean((r.u - exact.u)[:, 200:] ** 2)) for r in (coarse, finer)]
    assert noise[0] > 3 * noise[1] > 0


def test_true_disturbance_moves_the_model_frequencies_only():
    settings = DigitalSettings(frequency_mismatch=(0.0, 0.01, 0.02, -0.03))
    moved = true_disturbance(PAPER, settings)
    for original, new in zip(PAPER.disturbance, moved, strict=True):
        assert new.offset == original.offset
        for s0, s1 in zip(original.sinusoids, new.sinusoids, strict=True):
            factor = {2.0: 1.01, 3.0: 1.02, 5.0: 0.97}[s0.frequency]
            assert s1.frequency == pytest.approx(s0.frequency * factor)
            assert (s1.amplitude, s1.phase) == (s0.amplitude, s0.phase)


@pytest.mark.parametrize(
    ("settings", "kwargs", "message"),
    [
        (DigitalSettings(sample_period=20.0), {}, "digital.sample_period must be at most"),
        (DigitalSettings(torque_limits=(1.0, 2.0, 3.0)), {}, "digital.torque_limits must have"),
        (DigitalSettings(frequency_mismatch=(0.1, 0.2)), {}, "digital.frequency_mismatch must"),
        (DigitalSettings(sample_period=1e-6), {}, "digital.sample_period must give at most"),
        (DigitalSettings(), {"substeps": 0}, "substeps must be an integer >= 1"),
        (DigitalSettings(), {"controller": "pid"}, "controller must be one of"),
    ],
)
def test_bad_input_is_one_input_error(settings, kwargs, message):
    with pytest.raises(InputError, match=message):
        simulate_digital(PAPER, settings, **kwargs)


# ----------------------------------------------------------------------------- both paths
FLOAT_CASES = [
    ("proposed", DigitalSettings(), {"sigma": 0.3}),
    (
        "proposed",
        DigitalSettings(method="tustin", delay=1, torque_limits=(30.0, 8.0)),
        {"sigma": 0.3},
    ),
    (
        "proposed",
        DigitalSettings(
            method="euler", velocity="difference", velocity_cutoff=200.0, angle_noise=1e-5
        ),
        {"sigma": 0.3},
    ),
    ("chen", DigitalSettings(method="tustin", torque_limits=(30.0, 8.0)), {"chen_c": 100.0}),
    ("chen", DigitalSettings(velocity_noise=1e-3), {"chen_c": 100.0}),
    ("ct", DigitalSettings(), {}),
    ("proposed", DigitalSettings(), {"sigma": 0.01}),  # diverges at t = 3 ms
    ("dob", DigitalSettings(), {}),
    ("dob", DigitalSettings(method="tustin", delay=1, torque_limits=(30.0, 8.0)), {}),
    ("eso", DigitalSettings(method="euler", velocity="difference", angle_noise=1e-5), {}),
    ("eso", DigitalSettings(method="tustin", torque_limits=(20.0, 5.0)), {}),
]


def test_every_float_path_is_checked_against_the_generic_one():
    assert {name for (arm, name) in FAST_LAWS} == {case[0] for case in FLOAT_CASES}
    assert {arm for (arm, name) in FAST_LAWS} == {TwoLinkArm}


@pytest.mark.parametrize(("controller", "settings", "kwargs"), FLOAT_CASES)
def test_generic_path_equals_the_float_path_on_the_paper_arm(controller, settings, kwargs):
    """The NumPy path of any arm against the 2-link float path: measured 5e-15 rad and 5e-13
    N m at most (closed-form M^-1 and 2 x 2 exponentials against eigh and aba-free NumPy)."""
    fast = simulate_digital(SHORT, settings, controller, **kwargs)
    generic = simulate_digital(SHORT, settings, controller, generic=True, **kwargs)
    assert (fast.path, generic.path) == ("two-link floats", "generic")
    assert (fast.status, fast.message) == (generic.status, generic.message)
    assert fast.t.size == generic.t.size
    assert np.max(np.abs(fast.q - generic.q)) < 1e-13
    assert np.max(np.abs(fast.u - generic.u)) < 1e-10 * max(1.0, np.max(np.abs(fast.u)))
    if settings.torque_limits is not None and settings.delay == 0:  # the saturation acts
        assert np.any(fast.u != fast.tau)


def test_a_registered_toy_observer_runs_its_own_law_on_the_generic_path():
    """A plug-in without a float path runs its digital_law on the generic path of the 2-link
    arm. Its torque at every sample is recomputed here from the run's own exact (q, q') by the
    zoh difference equations of z' = X M-bar^-1 (N-bar - u - X q' - z), Phi = expm(-Ts X
    M-bar^-1) by SciPy, written from the module docstring of Chen's observer: agreement to
    1e-9 N m (round-off of the two exponentials, measured ~1e-12, over a 25 N m torque)."""
    settings = DigitalSettings(sample_period=1e-4, torque_limits=(20.0, 8.0))
    with OBSERVERS.registered(DiagonalChen):
        scenario = PAPER.replace(t_final=0.1, samples=101)  # its observers: with the toy
        run = simulate_digital(scenario, settings, DiagonalChen(400.0))
        by_name = simulate_digital(scenario.replace(), settings, "chen_diagonal")
    assert (run.path, run.controller, run.outcome) == (
        "generic law, two-link float plant",
        "chen_diagonal",
        "finished",
    )
    assert run.to_dict()["observer"] == {"name": "chen_diagonal", "c": 400.0}
    assert by_name.to_dict()["observer"]["c"] == 1000.0  # the table's default
    model, T, X = scenario.arm("nominal"), settings.sample_period, 400.0 * np.eye(2)
    limits = np.array(settings.torque_limits)
    xi = None
    for k in range(run.t.size):
        q, w = run.q[:, k], run.dq[:, k]
        qd, dqd, ddqd = (signals_at(scenario.reference, run.t[k], order) for order in (0, 1, 2))
        M, n_bar = model.inertia(q), model.bias(q, w)
        v = ddqd + scenario.kp * (qd - q) + scenario.kd * (dqd - w)
        z = -X @ w if k == 0 else xi
        tau = M @ v + n_bar - z - X @ w
        u = np.clip(tau, -limits, limits)
        np.testing.assert_allclose(run.tau[:, k], tau, rtol=0, atol=1e-9)
        np.testing.assert_allclose(run.u[:, k], u, rtol=0, atol=1e-9)
        c = n_bar - u - X @ w
        xi = c + expm(-T * X @ np.linalg.inv(M)) @ (z - c)
    assert np.max(np.abs(run.u[0])) == 20.0  # the limit was reached


def test_an_unregistered_object_is_refused_not_run_as_computed_torque():
    for bad in (object(), DiagonalChen(400.0)):  # the toy class is not registered here
        with pytest.raises(InputError, match="controller must be an instance of a registered"):
            simulate_digital(SHORT, DigitalSettings(), bad)


# ----------------------------------------------------------------------------- URDF arms
@pytest.fixture(scope="module")
def three_link():
    pytest.importorskip("pinocchio")
    from imdob.scenario.model import robot_scenario

    path = Path(__file__).parents[1] / "data" / "three_link_planar.urdf"
    return robot_scenario(str(path)).replace(t_final=0.5, samples=501)


def test_urdf_arm_runge_kutta_steps_against_dop853(three_link):
    """Measured 2.6e-13 rad (3-link, 1 kHz, one step per sample); DOP853 on M^-1 (u - N) from
    crba and nonLinearEffects, independent of the run's aba."""
    run = simulate_digital(three_link, DigitalSettings(), "ct", t_final=0.1)
    assert run.path == "generic" and run.substeps == 1
    assert plant_integration_error(three_link, run, samples=30) < 1e-12


def test_urdf_arm_approaches_the_continuous_simulation(three_link):
    """Exact sensors, zoh: the distance to LSODA (rtol 1e-10) halves with Ts -- the hold's
    first-order error -- measured 1.04e-4 and 5.2e-5 rad at 1e-4 and 5e-5 s (ratio 2.000)."""
    reference = simulate(three_link, "ct", rtol=1e-10, atol=1e-12)
    errors = []
    for T in (1e-4, 5e-5):
        run = simulate_digital(three_link, DigitalSettings(sample_period=T), "ct")
        errors.append(float(np.max(np.abs(run.q[:, :: round(1e-3 / T)] - reference.q))))
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.02)
    assert errors[1] < 1e-4


@pytest.mark.slow
@pytest.mark.parametrize(
    ("controller", "changes", "periods", "bound"),
    [
        ("proposed", {"sigma": 0.5}, (4e-5, 2e-5), 0.02),
        ("chen", {"c": 100.0}, (1e-4, 5e-5), 3e-3),
    ],
)
def test_urdf_arm_observers_approach_the_continuous_simulation(
    three_link, controller, changes, periods, bound
):
    """Measured: proposed 0.0202 -> 0.0103 rad (ratio 1.96), Chen 3.57e-3 -> 1.73e-3 (2.06)."""
    scenario = three_link.replace_observer(controller, **changes)
    reference = simulate(scenario, controller, rtol=1e-10, atol=1e-12)
    errors = []
    for T in periods:
        run = simulate_digital(scenario, DigitalSettings(sample_period=T), controller)
        errors.append(float(np.max(np.abs(run.q[:, :: round(1e-3 / T)] - reference.q))))
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.05)
    assert errors[1] < bound


def test_urdf_arm_sensors_saturation_delay_and_divergence(three_link):
    limits = (60.0, 40.0, 3.0)
    settings = DigitalSettings(
        sample_period=1e-4,
        delay=1,
        torque_limits=limits,
        encoder_resolution=1e-5,
        velocity="difference",
        velocity_cutoff=500.0,
        angle_noise=1e-6,
    )
    run = simulate_digital(three_link, settings, "chen", chen_c=100.0, t_final=0.2)
    assert run.success and run.q.shape == (3, 2001)
    assert run.joint_names == ("joint1", "joint2", "joint3")
    np.testing.assert_array_equal(run.u[:, 0], 0.0)
    clipped = np.clip(run.tau[:, :-1], -np.array(limits)[:, None], np.array(limits)[:, None])
    np.testing.assert_array_equal(run.u[:, 1:], clipped)
    assert run.metrics().peak_torque[2] == pytest.approx(3.0) and run.metrics().saturated_share > 0
    again = simulate_digital(three_link, settings, "chen", chen_c=100.0, t_final=0.2)
    np.testing.assert_array_equal(run.u, again.u)
    unstable = simulate_digital(three_link, DigitalSettings(), "proposed", sigma=0.3)
    assert unstable.outcome == "diverged" and unstable.t_failure < 0.01
    assert unstable.message.startswith(f"diverged at t = {unstable.t_failure:.4g} s: |tau")
    assert np.all(np.isfinite(unstable.q))


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        (DigitalSettings(torque_limits=(1.0, 2.0)), "digital.torque_limits must have one limit"),
        (DigitalSettings(frequency_mismatch=(0.1, 0.2)), "digital.frequency_mismatch must"),
    ],
)
def test_urdf_arm_bad_lengths_are_one_input_error(three_link, settings, message):
    with pytest.raises(InputError, match=message):
        simulate_digital(three_link, settings, "ct")


def test_run_figure_has_a_panel_per_joint(three_link):
    run = simulate_digital(three_link, DigitalSettings(), "ct", t_final=0.05)
    fig = run.plot(kind="torque")
    titles = [ax.get_title() for ax in fig.axes if ax.get_visible()]
    assert titles == ["joint1", "joint2", "joint3"]
    paper = simulate_digital(SHORT, DigitalSettings(), "ct", t_final=0.05)
    assert len(paper.plot().axes) == 2


@pytest.mark.parametrize("observer", ["dob", "eso"])
def test_new_observers_limit_is_confirmed_on_the_nonlinear_arm(observer):
    """The linear sample-period limit of the DOB and the ESO (7.3 ms and 9.0 ms on the paper
    arm) checked by a second route: the sampled-data run on the nonlinear arm finishes at 0.8x
    the limit and diverges at 1.25x, as for the proposed observer."""
    settings = DigitalSettings()
    limit = sample_period_limit(LinearLoop.from_scenario(PAPER), settings, observer).value
    below = simulate_digital(
        PAPER, dataclasses.replace(settings, sample_period=0.8 * limit), observer
    )
    above = simulate_digital(
        PAPER, dataclasses.replace(settings, sample_period=1.25 * limit), observer
    )
    assert below.outcome == "finished" and above.outcome == "diverged"
