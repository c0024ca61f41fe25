"""``imdob simulate``: keys per controller, statuses, trajectory files, one-line errors (exit 2)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from imdob.cli import main
from imdob.controllers import CONTROLLERS

DESIGN_KEYS = {
    "controller",
    "sigma",
    "t_final",
    "samples",
    "rms_error",
    "ss_max_error",
    "wall_seconds",
    "solver",
    "status",
    "outcome",
    "success",
    "message",
    "t_failure",
}


def _json(capsys, *args: str) -> dict:
    assert main(["simulate", *args, "--json"]) == 0
    out, err = capsys.readouterr()
    assert err == "" and out.count("\n") == 1
    return json.loads(out)


@pytest.mark.parametrize("controller", ["nominal", "ct", "proposed", "chen"])
def test_json_per_controller(capsys, controller: str) -> None:
    data = _json(capsys, "--controller", controller)
    assert set(data) >= DESIGN_KEYS
    assert data["controller"] == controller
    assert data["t_final"] == 10.0 and data["samples"] == 10001
    assert len(data["rms_error"]) == len(data["ss_max_error"]) == 2
    assert ("rms_diff_nominal" in data) == (controller != "nominal")
    assert data["sigma"] == (0.001 if controller == "proposed" else None)
    assert {"method", "rtol", "atol", "nsteps", "nfev", "njev", "nlu"} <= set(data["solver"])
    assert data["windows"] == {
        "rms": "whole horizon [0, 10] s, 10001 samples",
        "ss_max": "second half [5, 10] s, 5001 samples",
    }
    assert (data["status"], data["success"], data["t_failure"]) == (0, True, None)


def test_sigma_and_alpha_poles(capsys) -> None:
    data = _json(capsys, "--sigma", "1/100", "--alpha-poles", "-2,-2,-2,-2,-2,-2,-2")
    assert data["sigma"] == 0.01
    assert data["alpha_poles"][0] == {"re": -2.0, "im": 0.0}
    complex_poles = "-1,-1,-1,-1+0.5j,-1-0.5j,-2+1j,-2-1j"
    assert _json(capsys, "--sigma", "0.1", "--alpha-poles", complex_poles)["sigma"] == 0.1


def test_text_output(capsys) -> None:
    assert main(["simulate", "--controller", "chen"]) == 0
    out = capsys.readouterr().out
    assert "controller chen" in out and "rms(q - q-bar)" in out and "LSODA" in out


def test_out_writes_the_trajectory(capsys, tmp_path: Path) -> None:
    out = tmp_path / "new" / "dir"
    data = _json(capsys, "--controller", "ct", "--out", str(out))
    path = out / "trajectory.csv"
    assert data["trajectory"] == str(path)
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    assert table.shape == (10001, 9)
    assert path.read_text().splitlines()[0] == "t,q1,q2,qd1,qd2,e1,e2,tau1,tau2"
    assert sorted(os.listdir(out)) == [".imdob-outputs", "trajectory.csv"]  # no temporary left


def test_a_diverged_run_is_a_result_exit_0(capsys, tmp_path: Path) -> None:
    """The issue-14 case: an internal model at 1e4 rad/s with sigma = 0.1 spins the arm.

    Before, simulate exited 0 with rms 5.85 and 48.8 rad as if the run were fine; now the
    status, time and quantity are the first line, JSON says success false, every metric is
    null, and --out holds the samples computed up to the failure."""
    scenario = tmp_path / "spinning.toml"
    scenario.write_text("[observer.internal_model]\nfrequencies = [0, 2, 3, 5, 1e4]\nsigma = 0.1\n")
    out = tmp_path / "out"
    data = _json(capsys, "--scenario", str(scenario), "--out", str(out))
    assert (data["status"], data["outcome"], data["success"]) == (-2, "diverged", False)
    assert 1.0 < data["t_failure"] < 1.3
    assert data["message"] == (
        f"diverged at t = {data['t_failure']:.4g} s: |qd2 - q2| exceeded 12.57 rad (2 turns)"
    )
    assert data["rms_error"] is data["ss_max_error"] is data["windows"] is None
    assert "rms_diff_nominal" not in data  # no nominal run: there is nothing to compare
    table = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    assert table.shape == (data["samples"], 9) and table[-1, 0] <= data["t_failure"]
    assert main(["simulate", "--scenario", str(scenario)]) == 0
    first, second = capsys.readouterr().out.splitlines()[:2]
    assert first.startswith("controller proposed, sigma = 0.1: DIVERGED at t = 1.16")
    assert second.startswith("  no metrics: the run did not finish")


def test_max_seconds_stops_a_run(capsys, tmp_path: Path) -> None:
    scenario = tmp_path / "spinning.toml"
    scenario.write_text("[observer.internal_model]\nfrequencies = [0, 2, 3, 5, 1e4]\nsigma = 0.1\n")
    data = _json(capsys, "--scenario", str(scenario), "--max-seconds", "0.1")
    assert (data["status"], data["outcome"]) == (-3, "stopped")
    assert data["message"].startswith("stopped after 0.1 s of wall time")


def test_what_the_grid_cannot_resolve_is_refused(capsys, tmp_path: Path) -> None:
    slow = tmp_path / "slow.toml"
    slow.write_text("[observer.internal_model]\nfrequencies = [0, 2, 3, 5, 1e6]\n")
    err = _error(capsys, "--scenario", str(slow))
    assert "observer.internal_model.frequencies must hold at most 100000 periods" in err
    assert "1.59e+06 periods on [0, 10] s), got 1000000.0" in err
    coarse = tmp_path / "coarse.toml"
    coarse.write_text("[simulation]\nsamples = 2\n")
    err = _error(capsys, "--scenario", str(coarse), "--controller", "ct")
    assert "simulation.samples must give 8 samples per period" in err and "got 2" in err


BAD_SCENARIOS = [
    ("[controller]\nkp = -45\n", "Hurwitz"),
    ("[controller]\nkd = 0\n", "Hurwitz"),
    ("[observer.internal_model]\nmu = 0\n", "observer.internal_model.mu must be > 0"),
    ("[observer.chen]\nc = 0\n", "observer.chen.c must be > 0"),
    ("[observer.internal_model]\nsigma = 1\n", "observer.internal_model.sigma must be in (0, 1)"),
    ("[initial]\nq = [0.17, 0.61, 0.0]\n", "initial.q must have length n = 2"),
    ("[simulation]\nt_final = -1\n", "simulation.t_final must be > 0"),
    ("[simulation]\nsamples = 1\n", "simulation.samples must be >= 2"),
    ("[plant.actual]\nm2 = 0\n", "plant.actual.m2 must be > 0"),
    ("[plant.nominal]\nl1 = -0.75\n", "plant.nominal.l1 must be > 0"),
    ("[plant.actual]\nI1 = 0\n", "plant.actual.I1 must be > 0"),
    ("[controller\nkp = 45\n", "line 1, column 12"),
]


def _error(capsys, *args: str) -> str:
    assert main(["simulate", *args]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith("imdob: error: ")
    return err


@pytest.mark.parametrize(("text", "message"), BAD_SCENARIOS, ids=[m for _, m in BAD_SCENARIOS])
def test_bad_scenario_is_one_line_exit_2(capsys, tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert message in _error(capsys, "--scenario", str(path))


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--sigma", "0"], "--sigma must be in (0, 1)"),
        (["--sigma", "1.5"], "--sigma must be in (0, 1)"),
        (["--sigma", "abc"], "--sigma must be a number"),
        (["--alpha-poles", "-1,-1"], "alpha_poles must have nu = 7 entries"),
        (["--alpha-poles", "-1,-1,-1,-1,-1,-1,1"], "open left half-plane"),
        (
            ["--controller", "imdob"],
            f"--controller must be one of {CONTROLLERS.listing()}, got 'imdob'",
        ),
        (["--method", "RK45"], "--method must be one of 'LSODA', 'Radau', 'BDF', got 'RK45'"),
        (["--max-seconds", "0"], "--max-seconds must be > 0"),
        (["--rtol", "2"], "--rtol must be in (0, 1)"),
        (["--atol", "0"], "--atol must be > 0"),
        (
            ["--sigma", "1e-308"],
            "--sigma must be >= 1.1e-44 for nu = 7 (sigma^nu must not underflow)",
        ),
        (["--scenario", "/nonexistent/paper.toml"], "--scenario must be an existing file"),
        (
            ["--controller", "chen", "--sigma", "0.1"],
            "--sigma applies only to --controller proposed, got --controller chen",
        ),
        (
            ["--controller", "ct", "--alpha-poles", "-1,-1,-1,-1,-1,-1,-1"],
            "--alpha-poles applies only to --controller proposed",
        ),
    ],
)
def test_bad_option_is_one_line_exit_2(capsys, args: list[str], message: str) -> None:
    assert message in _error(capsys, *args)


def test_out_must_be_a_directory(capsys, tmp_path: Path) -> None:
    file = tmp_path / "file"
    file.write_text("x")
    assert "--out must be a directory" in _error(capsys, "--out", str(file))


def test_python_dash_m(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "imdob", "simulate", "--controller", "nominal", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["controller"] == "nominal"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["simulate", "--out", ""], "--out must be a directory path, got ''"),
        (["loop", "--out", ""], "--out must be a directory path, got ''"),
        (["report", "--out", ""], "--out must be a directory path, got ''"),
        (["report", "--out", "."], "--out must name a directory (not '.', '..' or '/'), got '.'"),
        (["report", "--out", "new/.."], "--out must name a directory (not '.', '..' or '/')"),
        (["loop", "--out", "o"], "--out must not hold a directory named 'loop.json', got 'o'"),
    ],
)
def test_unusable_out_is_refused_before_any_work(capsys, monkeypatch, tmp_path, argv, message):
    """Nothing is written (not even into the working directory) and nothing is computed."""
    (tmp_path / "o" / "loop.json").mkdir(parents=True)
    monkeypatch.chdir(tmp_path)
    assert main([*argv, "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith("imdob: error: ")
    assert message in err, err
    assert sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*")) == ["o", "o/loop.json"]


def test_non_finite_metrics_fail_and_write_nothing(capsys, monkeypatch, tmp_path: Path) -> None:
    """A NaN in the results is exit 1 in text mode too, before the trajectory is written."""
    from imdob.simulation.simulate import SimulationResult

    to_dict = SimulationResult.to_dict
    monkeypatch.setattr(
        SimulationResult, "to_dict", lambda self, *a: {**to_dict(self, *a), "rms_error": [np.nan]}
    )
    assert main(["simulate", "--controller", "ct", "--out", str(tmp_path / "out")]) == 1
    out, err = capsys.readouterr()
    assert out == ""
    assert err == (
        "imdob: error: imdob simulate failed: ValueError: non-finite number nan in JSON output\n"
    )
    assert not (tmp_path / "out").exists()
