"""The gallery scripts of ``examples/`` run as a user runs them, each in a fresh interpreter.

Each is run with ``--out`` in a temporary folder under a time bound, must exit 0, print the
short repr of its results (the verdict lines, whose values the paper and the README state:
the certified poles, sigma = 0.001 unstable at 1 kHz, every case of the small campaign ok)
and write its figures. All three take more than 20 s on this 2-core machine (measured
13-19 s of CPU each, 1-2 min of wall time under load): slow.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
#: Seconds one script may take (its wall time under load was at most 2.1 min).
TIME_BOUND = 900


def run_example(name: str, out: Path) -> str:
    """Run ``examples/<name>`` with ``--out out``; return its standard output."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "MPLBACKEND": "Agg"}
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / name), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=TIME_BOUND,
        env=env,
        cwd=out.parent,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def need(module: str, extra: str) -> None:
    """Skip, naming the extra, when ``module`` is not installed."""
    if importlib.util.find_spec(module) is None:
        pytest.skip(f"needs the {extra} extra ({module} is not installed)")


def test_every_example_is_short_and_says_what_it_shows():
    scripts = sorted(EXAMPLES.glob("*.py"))
    assert [p.name for p in scripts] == ["campaign_dask.py", "paper_arm.py", "urdf_arm.py"]
    for path in scripts:
        text = path.read_text(encoding="utf-8")
        assert len(text.splitlines()) < 60, path.name
        assert text.startswith('"""'), path.name


@pytest.mark.slow
def test_paper_arm_example(tmp_path):
    out = tmp_path / "figures"
    stdout = run_example("paper_arm.py", out)
    assert "verdict: verified: poles 0, 2*I, -2*I, 3*I, -3*I, 5*I, -5*I" in stdout
    assert "proposed stable, chen stable" in stdout
    assert "sigma = 0.001: UNSTABLE at 1000 Hz" in stdout
    # the sampled-data run at 1.5 sigma_min finishes
    run = stdout.split("<DigitalRun: ")[1]
    assert run.splitlines()[1] == "  outcome: finished"
    names = {p.name for p in out.glob("*.png")}
    assert {"poles.png", "tracking_error.png", "loop_nyquist.png"} <= names
    assert any(n.startswith("digital_error_sigma_") for n in names)


@pytest.mark.slow
def test_urdf_arm_example(tmp_path):
    need("pinocchio", "robots")
    out = tmp_path / "figures"
    stdout = run_example("urdf_arm.py", out)
    assert "<RobustResult: robust analysis on configuration" in stdout
    assert "verdict (condition (15)): " in stdout
    assert "<SimulationResult: proposed run of ur5_payload, sigma = 0.01>" in stdout
    assert "mass_range = [0.0, 2.0]" in (out / "ur5_payload.toml").read_text()
    assert {"condition_15.png", "tracking_error.png"} <= {p.name for p in out.glob("*.png")}


@pytest.mark.slow
def test_campaign_example(tmp_path):
    need("distributed", "campaign")
    need("pandas", "test")
    out = tmp_path / "campaign"
    stdout = run_example("campaign_dask.py", out)
    assert "done: 6 of 6 cases" in stdout and "status: ok 6" in stdout
    assert "observer.internal_model.sigma" in stdout  # the pandas table's columns
    results = out / "results"
    assert (results / "report.html").is_file() and (results / "results.csv").is_file()
    rows = (results / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + 6  # header and one row per case
