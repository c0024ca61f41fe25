"""Closed-loop simulation: accuracy, realization equivalence, metrics, statuses, limits, outputs."""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from imdob.cli.common import to_jsonable
from imdob.controllers import ComputedTorque
from imdob.errors import InputError, SimulationError
from imdob.scenario.model import load_scenario, signals_at
from imdob.scenario.resolution import MAX_PERIODS
from imdob.simulation.closed_loop import RunLimits
from imdob.simulation.integrators import INTEGRATORS
from imdob.simulation.metrics import STATUSES
from imdob.simulation.simulate import (
    SimulationResult,
    check_resolution,
    simulate,
)

PAPER = load_scenario()


def _digits_agree(a: float, b: float, digits: int = 3) -> bool:
    """``a`` equals ``b`` to half a unit in the ``digits``-th significant digit of ``b``."""
    unit = 10.0 ** (np.floor(np.log10(abs(b))) - (digits - 1))
    return abs(a - b) <= 0.5 * unit


@pytest.fixture(scope="module")
def runs() -> dict[str, SimulationResult]:
    """One run of each controller on the paper scenario (sigma = 0.001) plus sigma = 0.1, 0.01."""
    out = {c: simulate(PAPER, c) for c in ("nominal", "ct", "proposed", "chen")}
    out["proposed_0.1"] = simulate(PAPER, "proposed", sigma=0.1)
    out["proposed_0.01"] = simulate(PAPER, "proposed", sigma=0.01)
    return out


def test_result_layout(runs: dict[str, SimulationResult]) -> None:
    r = runs["proposed"]
    assert r.t.shape == (10001,) and r.t[0] == 0.0 and r.t[-1] == 10.0
    for name in ("q", "dq", "qd", "e", "tau", "tau_d"):
        assert getattr(r, name).shape == (2, 10001)
    assert r.states["zeta"].shape == (2, 10001) and r.states["eta"].shape == (2, 7, 10001)
    assert runs["chen"].states["z"].shape == (2, 10001) and runs["ct"].states == {}
    np.testing.assert_allclose(r.q[:, 0], PAPER.q0)
    np.testing.assert_allclose(r.states["zeta"][:, 0], PAPER.dq0)  # zeta(0) = q'(0)
    np.testing.assert_allclose(r.e, r.qd - r.q, atol=1e-15)
    np.testing.assert_allclose(r.tau_d, signals_at(PAPER.disturbance, r.t), atol=1e-13)
    np.testing.assert_array_equal(runs["nominal"].tau_d, 0.0)
    s = r.solver
    assert s.method == "LSODA" and s.rtol == 1e-8 and s.atol == 1e-10
    assert s.nsteps > 0 and s.nfev > 0 and s.njev > 0 and s.nlu == s.njev and s.wall_seconds > 0
    assert s.stiff_share == 1.0  # the observer loop is stiff throughout: BDF + analytic J
    assert r.sigma == 0.001 and runs["chen"].sigma is None
    assert not r.q.flags.writeable and not r.states["eta"].flags.writeable  # a frozen record


def test_nominal_run_is_exact_well_below_every_reported_difference(runs) -> None:
    """q-bar against e = exp(Ae t) e(0) (eq. 4 on the exact model): error 5e-10 rad measured.

    The smallest difference imdob reports is max |e2| over the second half at sigma = 0.001
    (7.7e-8 rad): the nominal error must stay 10x below it, and it is ~150x below.
    """
    nominal = runs["nominal"]
    e0 = np.concatenate([nominal.e[:, 0], signals_at(PAPER.reference, 0.0, 1) - PAPER.dq0])
    exact = ComputedTorque.from_scenario(PAPER).nominal_error(nominal.t, e0)
    error = np.max(np.abs(nominal.e - exact[:2]))
    smallest = min(
        min(runs["proposed"].metrics(nominal).ss_max_error),
        min(runs["proposed"].metrics(nominal).rms_diff_nominal),
    )
    assert error < 5e-9
    assert error < smallest / 10


@pytest.mark.parametrize("sigma", [0.3, 0.1])
def test_eta_coordinates_equal_the_paper_realization(sigma: float) -> None:
    """The closed loop with chi of eq. (11) is the eta loop in other coordinates.

    Both runs use the same tolerances in eta units (atol scaled by chi = sigma Delta^-1 eta);
    each is within 5e-9 rad of a run with 100x tighter tolerances (measured), so the angles must
    agree to 2e-8 and chi must equal sigma Delta^-1 eta to the same relative accuracy.
    """
    eta = simulate(PAPER, "proposed", sigma=sigma)
    chi = simulate(PAPER, "proposed", sigma=sigma, realization="paper")
    assert np.max(np.abs(eta.q - chi.q)) < 2e-8
    assert np.max(np.abs(eta.tau - chi.tau)) < 1e-5
    scale = sigma ** (1.0 - np.arange(1.0, 8.0))
    mapped = eta.states["eta"] * scale[None, :, None]
    peak = np.abs(mapped).max(axis=(0, 2))
    assert np.all(np.abs(chi.states["chi"] - mapped).max(axis=(0, 2)) <= 1e-6 * peak)


def test_metrics_stable_to_three_digits_when_tolerances_shrink_tenfold() -> None:
    """sigma = 0.01: every metric at (rtol, atol) and at (rtol, atol) / 10 agrees to 3 digits."""
    base = [simulate(PAPER, c, sigma=0.01) for c in ("nominal", "proposed")]
    tight = [simulate(PAPER, c, sigma=0.01, rtol=1e-9, atol=1e-11) for c in ("nominal", "proposed")]
    m0 = base[1].metrics(base[0])
    m1 = tight[1].metrics(tight[0])
    for key in ("rms_error", "ss_max_error", "rms_diff_nominal"):
        for a, b in zip(getattr(m0, key), getattr(m1, key), strict=True):
            assert _digits_agree(a, b), (key, a, b)


def test_lsoda_agrees_with_radau_at_tight_tolerances() -> None:
    """Two different stiff integrators (BDF in LSODA, Radau IIA in solve_ivp) on the same f, J.

    On [0, 4] s: the transient and a whole period of every disturbance frequency (2, 3, 5 rad/s),
    at 40 % of the cost of the 10 s horizon (Radau in Python is the slow one). Measured: max
    |q_LSODA - q_Radau| = 5e-12 rad (8e-12 on [0, 10] s), and each is within 5e-12 of a run at
    rtol 1e-12 / atol 1e-14; 1e-9 leaves a factor 100 for other platforms and BLAS."""
    short = PAPER.replace(t_final=4.0, samples=4001)
    a = simulate(short, "proposed", sigma=0.01, rtol=1e-10, atol=1e-12)
    b = simulate(short, "proposed", sigma=0.01, rtol=1e-10, atol=1e-12, method="Radau")
    assert np.max(np.abs(a.q - b.q)) < 1e-9
    assert b.solver.method == "Radau" and b.solver.stiff_share is None


def test_metrics_follow_their_definitions(runs) -> None:
    r, nominal = runs["chen"], runs["nominal"]
    m = r.metrics(nominal)
    half = r.t >= 5.0
    for i in range(2):
        assert m.rms_error[i] == pytest.approx(np.sqrt(np.mean((r.qd[i] - r.q[i]) ** 2)))
        assert m.ss_max_error[i] == pytest.approx(np.max(np.abs(r.qd[i, half] - r.q[i, half])))
        assert m.rms_diff_nominal[i] == pytest.approx(
            np.sqrt(np.mean((r.q[i] - nominal.q[i]) ** 2))
        )
    assert m.ss_window == (5.0, 10.0) and m.rms_window == (0.0, 10.0)
    assert runs["nominal"].metrics().rms_diff_nominal is None
    with pytest.raises(InputError, match="same grid"):
        r.metrics(simulate(PAPER.replace(samples=1001), "nominal"))


def test_paper_claims(runs) -> None:
    """Section V: CT degrades, the proposed controller recovers q-bar as sigma shrinks, and it
    beats Chen's (c = 1000); Chen's steady-state error is the paper's 5e-4 rad."""
    nominal = runs["nominal"]
    diff = {
        s: runs[k].metrics(nominal).rms_diff_nominal[0]
        for s, k in ((0.1, "proposed_0.1"), (0.01, "proposed_0.01"), (0.001, "proposed"))
    }
    assert diff[0.1] > diff[0.01] > diff[0.001]
    slope = np.polyfit(np.log10(list(diff)), np.log10(list(diff.values())), 1)[0]
    assert (
        1.0 < slope < 2.0
    )  # q - q-bar = O(sigma) (singular perturbation), faster pre-asymptotically
    assert runs["ct"].metrics(nominal).rms_diff_nominal[0] > 1e3 * diff[0.001]
    chen = max(runs["chen"].metrics().ss_max_error)
    assert 3e-4 < chen < 8e-4  # paper: 5e-4
    ours = {k: max(runs[k].metrics().ss_max_error) for k in ("proposed_0.1", "proposed")}
    assert 15 < chen / ours["proposed_0.1"] < 40  # paper: "about 25 times"
    assert chen / ours["proposed"] > 1e3


#: The issue-14 case: an internal model at 1e4 rad/s with sigma = 0.1 spins the arm (the old
#: simulator reported rms 5.85 and 48.8 rad as a finished run).
SPINNING = PAPER.replace_observer(
    "proposed", frequencies=(0.0, 2.0, 3.0, 5.0, 1e4), alpha_poles=(-1.0 + 0j,) * 9
)


@pytest.fixture(scope="module")
def weak() -> SimulationResult:
    """mu = 0.1 with sigma = 0.1: the fast loop is unstable."""
    return simulate(PAPER.replace_observer("proposed", mu=0.1), "proposed", sigma=0.1)


def test_a_diverging_run_is_a_result_with_its_status_and_time(weak: SimulationResult) -> None:
    assert (weak.status, weak.outcome, weak.success) == (-2, "diverged", False)
    assert STATUSES[weak.status] == "diverged"
    assert 0.1 < weak.t_failure < 2.0
    assert weak.message.startswith(f"diverged at t = {weak.t_failure:.4g} s: ")
    assert weak.summary == f"diverged at t = {weak.t_failure:.3g} s"
    # the arrays hold the grid samples up to the failure, and only finite values
    grid = PAPER.time_grid
    k = weak.t.size
    np.testing.assert_array_equal(weak.t, grid[:k])
    assert grid[k - 1] <= weak.t_failure < grid[k] + 1e-3
    assert weak.q.shape == weak.tau.shape == (2, k) and np.all(np.isfinite(weak.tau))
    with pytest.raises(SimulationError, match=r"at t = .*diverged") as info:
        weak.raise_for_status()
    assert info.value.t == weak.t_failure
    with pytest.raises(SimulationError):
        weak.metrics()  # the numbers of a run that did not finish are not results


def test_samples_of_a_diverged_run_are_those_of_the_run_on_the_shorter_horizon(weak) -> None:
    """Independent of the stop logic: the same loop integrated on [0, t_(k-1)] finishes, and
    its samples are the diverged run's (same steps, LSODA does not step to the outputs)."""
    k = weak.t.size
    short = simulate(
        PAPER.replace(t_final=float(weak.t[-1]), samples=k).replace_observer("proposed", mu=0.1),
        "proposed",
        sigma=0.1,
    )
    assert short.success
    np.testing.assert_allclose(short.t, weak.t, rtol=1e-14)
    np.testing.assert_allclose(short.q, weak.q, rtol=0, atol=1e-9)


def test_the_failure_time_is_where_the_quantity_crosses_its_bound() -> None:
    """With the angle bound doubled the run goes on; its error first exceeds two turns within
    one grid step (1 ms) of the time the default limits reported. Both on [0, 1.5] s, the same
    1 ms grid as the 10 s run (LSODA does not step to the outputs, so the steps up to the failure
    are those of the 10 s run): the crossing is at 1.161 s, and the wide run, which goes on
    to t_final, costs a seventh of the 10 s one."""
    spinning = SPINNING.replace(t_final=1.5, samples=1501)
    r = simulate(spinning, "proposed", sigma=0.1)
    assert r.outcome == "diverged" and "|qd2 - q2| exceeded 12.57 rad (2 turns)" in r.message
    wide = simulate(spinning, "proposed", sigma=0.1, limits=RunLimits(angle_error=8 * math.pi))
    over = np.max(np.abs(wide.e), axis=0) > 4 * math.pi
    assert over.any() and np.max(np.abs(r.e)) <= 4 * math.pi
    assert abs(wide.t[np.argmax(over)] - r.t_failure) <= 1e-3
    assert 1.0 < r.t_failure < 1.3  # measured 1.161 s


@pytest.mark.parametrize(
    ("limits", "quantity", "unit"),
    [(RunLimits(rate_error=0.6), "rate", "rad/s"), (RunLimits(torque=30.0), "tau", "N m")],
)
def test_every_limit_is_reported_by_name_at_its_crossing(runs, limits, quantity, unit) -> None:
    """The finished computed-torque run, read independently: the first sample where the rate
    error (or the torque) leaves the bound names the joint, and the time: the crossing lies
    between the last sample kept and the time reported, at most one integrator step (here
    under 20 ms) before it."""
    ct = runs["ct"]
    rate = signals_at(PAPER.reference, ct.t, 1) - ct.dq
    values, bound = (rate, 0.6) if quantity == "rate" else (ct.tau, 30.0)
    k = int(np.argmax(np.max(np.abs(values), axis=0) > bound))
    joint = int(np.argmax(np.abs(values[:, k]))) + 1
    label = f"|qd{joint}' - q{joint}'|" if quantity == "rate" else f"|tau{joint}|"
    r = simulate(PAPER, "ct", limits=limits)
    assert r.outcome == "diverged" and f"{label} exceeded {bound:g} {unit}" in r.message
    assert r.t[-1] < ct.t[k] <= r.t_failure + 1e-3 and r.t_failure - ct.t[k] < 0.02
    with pytest.raises(InputError, match=r"limits\.torque must be > 0"):
        RunLimits(torque=0.0)


def test_the_budget_stops_a_run_and_says_so() -> None:
    r = simulate(SPINNING, "proposed", sigma=0.1, max_seconds=0.1)
    assert (r.status, r.outcome) == (-3, "stopped")
    assert r.message.startswith("stopped after 0.1 s of wall time")
    assert 0 < r.t_failure < 1.0 and r.t[-1] <= r.t_failure
    assert r.solver.wall_seconds < 1.0  # it stops within a step of the budget
    with pytest.raises(InputError, match="max_seconds must be > 0"):
        simulate(PAPER, max_seconds=0)


def test_solver_failure_is_a_status() -> None:
    r = simulate(PAPER, "proposed", rtol=1e-16, atol=1e-22)
    assert (r.status, r.outcome, r.t_failure) == (-1, "failed", 0.0)
    assert "LSODA gave up" in r.message and r.t.size == 1


def test_radau_stops_at_the_same_divergence(weak: SimulationResult) -> None:
    radau = simulate(
        PAPER.replace_observer("proposed", mu=0.1), "proposed", sigma=0.1, method="Radau"
    )
    assert radau.outcome == "diverged" and abs(radau.t_failure - weak.t_failure) < 5e-3
    assert np.all(np.isfinite(radau.q))


def test_resolution_rules_refuse_before_any_work() -> None:
    """The outer loop's fastest mode is |s| = sqrt(45) for s^2 + 10 s + 45 (complex roots):
    8 samples per period on [0, 10] s need 10 sqrt(45) 8 / (2 pi) = 85.4 intervals."""
    check_resolution(PAPER.replace(samples=87))
    with pytest.raises(InputError, match=r"simulation.samples must give 8 samples .* >= 87 .*86"):
        simulate(PAPER.replace(samples=86), "ct")
    fast = PAPER.replace_observer(
        "proposed", frequencies=(0.0, 2.0, 3.0, 5.0, 1e6), alpha_poles=(-1.0 + 0j,) * 9
    )
    periods = 1e6 * 10 / (2 * math.pi)
    count = re.escape(f"{periods:.3g}")
    with pytest.raises(
        InputError, match=rf"observer\.internal_model\.frequencies .* {count} periods"
    ):
        simulate(fast, "proposed")
    assert periods > MAX_PERIODS > 1e4 * 10 / (2 * math.pi)  # SPINNING is accepted
    check_resolution(fast, "ct")  # computed torque has no internal model


def test_windows_name_their_samples() -> None:
    m = simulate(PAPER.replace(samples=101), "ct").metrics()
    assert (m.rms_samples, m.ss_samples) == (101, 51)  # t = 5.0 is a grid point of 0.1 s
    assert m.windows == {
        "rms": "whole horizon [0, 10] s, 101 samples",
        "ss_max": "second half [5, 10] s, 51 samples",
    }


def test_integrators_registry() -> None:
    assert INTEGRATORS.names == ("LSODA", "Radau", "BDF")
    assert "cross-checks" in INTEGRATORS.help()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"controller": "pid"}, "controller must be one of"),
        ({"method": "RK45"}, "method must be one of"),
        ({"rtol": 0.0}, "rtol must be in"),
        ({"atol": -1.0}, "atol must be > 0"),
        ({"sigma": 1.0}, "sigma must be in"),
        ({"alpha_poles": [-1, -1]}, "alpha_poles must have nu = 7"),
        ({"torque_scale": 0.0}, "torque_scale must be > 0"),
    ],
)
def test_bad_arguments(kwargs: dict, message: str) -> None:
    with pytest.raises(InputError, match=message):
        simulate(PAPER, **kwargs)


def test_to_dict_has_the_design_keys(runs) -> None:
    d = runs["proposed"].to_dict(runs["nominal"])
    for key in ("controller", "sigma", "t_final", "samples", "rms_error", "ss_max_error"):
        assert key in d
    assert {"rms_diff_nominal", "wall_seconds", "solver"} <= set(d)
    assert {"method", "rtol", "atol", "nsteps", "nfev", "njev", "nlu"} <= set(d["solver"])
    assert (d["status"], d["outcome"], d["success"], d["t_failure"]) == (0, "finished", True, None)
    assert d["message"] == "finished: reached t_final = 10 s"
    assert "rms_diff_nominal" not in runs["nominal"].to_dict()
    json.dumps(to_jsonable(d), allow_nan=False)


def test_to_dict_of_a_failed_run_has_no_numbers(weak, runs) -> None:
    d = weak.to_dict(runs["nominal"])
    assert (d["status"], d["outcome"], d["success"]) == (-2, "diverged", False)
    assert d["t_failure"] == weak.t_failure and d["samples"] == weak.t.size
    assert d["rms_error"] is d["ss_max_error"] is d["rms_diff_nominal"] is d["windows"] is None
    json.dumps(to_jsonable(d), allow_nan=False)


@pytest.mark.parametrize("kind", ["angles", "error", "torque", "disturbance"])
def test_plot_returns_a_figure(runs, kind: str) -> None:
    fig = runs["proposed"].plot(kind)
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "Time [s]" and ax.get_legend() is not None


def test_plot_into_given_axes_and_a_failed_run(weak) -> None:
    fig = Figure()
    ax = fig.add_subplot()
    assert weak.plot("error", ax=ax) is fig
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[-1] == weak.summary and ax.get_xlim() == (0.0, 10.0)


def test_plot_labels_and_bad_kind(runs) -> None:
    labels = [t.get_text() for t in runs["nominal"].plot().axes[0].get_legend().get_texts()]
    assert labels == ["qd1", "qd2", "q̄1", "q̄2"]
    with pytest.raises(InputError, match="kind"):
        runs["ct"].plot("phase")


def test_trajectory_csv(runs, tmp_path: Path) -> None:
    path = runs["chen"].write_trajectory(tmp_path / "run" / "trajectory.csv")
    lines = path.read_text().splitlines()
    assert lines[0] == "t,q1,q2,qd1,qd2,e1,e2,tau1,tau2"
    assert len(lines) == 10002
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(table[:, 0], runs["chen"].t)
    np.testing.assert_array_equal(table[:, 7:9], runs["chen"].tau.T)  # repr: exact round trip
    assert os.listdir(path.parent) == ["trajectory.csv"]


def test_trajectory_write_is_atomic(runs, tmp_path: Path, monkeypatch) -> None:
    target = tmp_path / "trajectory.csv"
    target.write_text("old\n")

    def fail(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        runs["ct"].write_trajectory(target)
    assert target.read_text() == "old\n"
    assert os.listdir(tmp_path) == ["trajectory.csv"]
