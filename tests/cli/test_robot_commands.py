"""Issue 10's "done when": ``imdob poles|loop|lmi|simulate|digital`` run on the UR5 and on a
user's URDF (the 3-link planar arm of tests/data), each answering for that arm (its number of
joints) with the verdicts the method predicts; ``report`` on a URDF arm is
tests/report/test_robot_report.py."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from imdob.cli import main

pytest.importorskip("pinocchio")
pytest.importorskip("example_robot_data")

THREE_LINK = str(Path(__file__).parents[1] / "data" / "three_link_planar.urdf")
ARMS = [("ur5", 6), (THREE_LINK, 3)]


def cli_json(capsys, *args: str) -> dict:
    assert main([*args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize(("robot", "n"), ARMS)
def test_poles_certify_the_internal_model_for_the_arm(capsys, robot, n):
    data = cli_json(capsys, "poles", "--robot", robot)
    assert data["verified"] is True
    # the template's frequencies {0, 2, 3, 5}: 1/(1 - Q) has simple poles 0, +-2j, +-3j, +-5j
    assert sorted(p["exact"] for p in data["poles"]) == sorted(
        ["0", "2*I", "-2*I", "3*I", "-3*I", "5*I", "-5*I"]
    )
    assert all(p["re"] == 0 and p["multiplicity"] == 1 for p in data["poles"])


@pytest.mark.parametrize(("robot", "n"), ARMS)
def test_loop_is_linearised_for_every_joint(capsys, robot, n):
    data = cli_json(capsys, "loop", "--robot", robot)
    assert len(data["configuration"]) == n and np.shape(data["M"]) == (n, n)
    # the template's actual arm is the model: M = M_bar, and the loops are stable
    np.testing.assert_allclose(data["M"], data["M_bar"], rtol=1e-12)
    assert data["closed_loop_stable"]["proposed"] is True


@pytest.mark.parametrize(("robot", "n"), ARMS)
def test_lmi_scans_the_arm(capsys, robot, n):
    data = cli_json(
        capsys, "lmi", "--robot", robot, "--no-scale", "--samples", "8", "--dense", "16"
    )
    assert data["n"] == n and data["hurwitz_samples"] == 16 and data["hurwitz"] is True
    assert data["local_search"]["evaluations"] >= data["local_search"]["starts"]


@pytest.mark.parametrize(("robot", "n"), ARMS)
def test_simulate_rejects_the_sinusoidal_disturbance(capsys, robot, n):
    """The internal model cancels the disturbance at {0, 2, 3, 5} rad/s: the steady-state
    error of the proposed controller is far below computed torque's (measured on the UR5:
    1.1e-6 rad against 3.5 rad at worst; more than 1e4 times smaller on every arm here)."""
    proposed = cli_json(capsys, "simulate", "--robot", robot)
    ct = cli_json(capsys, "simulate", "--robot", robot, "--controller", "ct")
    assert proposed["success"] and ct["success"]
    assert len(proposed["rms_error"]) == n
    assert max(proposed["ss_max_error"]) < 1e-4 * max(ct["ss_max_error"])


@pytest.mark.parametrize(("robot", "n"), ARMS)
def test_digital_analyses_the_arm(capsys, robot, n):
    data = cli_json(capsys, "digital", "--robot", robot)
    assert data["scenario"] == Path(robot).stem and data["sample_rate"] == 1000.0
    assert data["label"].count(",") == n - 1  # "coupled arm at q* = (q1, ..., qn) rad"
    assert data["sample_period_limit"] > 0
