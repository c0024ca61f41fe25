"""``simulate()`` and ``imdob simulate`` on URDF arms: the Panda through ``--robot`` and a short
scenario, against an independent integration of the paper's laws (paper_laws.py); torque used
against the URDF's effort; the paper's arm as two URDFs against the built-in arm; bad lengths
for n."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from paper_laws import paper_rhs, scenario_law
from robot_scenarios import DATA, PANDA_EFFORT, cli_json, robot_scenario_file
from scipy.integrate import solve_ivp

from imdob.cli import main
from imdob.scenario.model import load_scenario, paper_toml_text
from imdob.simulation.simulate import simulate

pytest.importorskip("pinocchio")


@pytest.fixture(scope="module")
def short_panda(tmp_path_factory) -> Path:
    return robot_scenario_file(tmp_path_factory.mktemp("panda"), "panda")


def test_simulate_robot_panda_reports_torque_against_effort(capsys) -> None:
    """``--robot panda``: the 10 s template run, 7 joints, and the peak torque against the
    URDF's effort per joint (measured 8.4 of 87 N m on joint 1 for the proposed controller)."""
    data = cli_json(capsys, "simulate", "--robot", "panda", "--controller", "proposed")
    assert (data["success"], data["samples"], data["scenario"]) == (True, 10001, "panda")
    assert len(data["rms_error"]) == len(data["rms_diff_nominal"]) == 7
    assert data["effort"] == list(PANDA_EFFORT)
    used = np.array(data["torque_peak"]) / np.array(PANDA_EFFORT)
    np.testing.assert_allclose(data["effort_used"], used, rtol=1e-15)
    assert np.all((used > 0) & (used < 1))
    assert max(data["ss_max_error"]) < 1e-5  # the internal model rejects the disturbance


def test_short_scenario_trajectory_text_and_peak(capsys, short_panda: Path, tmp_path) -> None:
    """``--scenario`` with ``[plant] robot``: the CSV has 7 columns per quantity and its torque
    columns give the reported peak; the text says the torque used is not enforced."""
    out = tmp_path / "run"
    data = cli_json(capsys, "simulate", "--scenario", str(short_panda), "--out", str(out))
    with open(out / "trajectory.csv") as handle:
        rows = list(csv.reader(handle))
    head = rows[0]
    assert head == ["t"] + [f"{k}{i}" for k in ("q", "qd", "e", "tau") for i in range(1, 8)]
    assert len(rows) == 1002
    tau = np.array([[float(v) for v in row[22:29]] for row in rows[1:]])
    assert np.max(np.abs(tau), axis=0).tolist() == data["torque_peak"]
    assert main(["simulate", "--scenario", str(short_panda), "--controller", "chen"]) == 0
    text = capsys.readouterr().out
    assert "peak |tau| / effort" in text and "87 (" in text and "(not enforced)" in text


@pytest.mark.parametrize(("controller", "sigma"), [("proposed", 0.1), ("chen", None)])
def test_panda_run_against_an_independent_integration(short_panda, controller, sigma) -> None:
    """simulate() (error coordinates, analytic Jacobian, LSODA in odeint) against the paper's
    laws in the physical variables (paper_laws.py) under SciPy's solve_ivp LSODA with a
    finite-difference Jacobian, 100x tighter: the angles agree to 1e-8 rad (measured 2.8e-9
    for the proposed controller, 5.6e-11 for Chen's; the reference takes 5 s for the proposed
    controller over 1 s, so it covers 0.3 s)."""
    scenario = load_scenario(short_panda)
    run = simulate(scenario, controller, sigma=sigma)
    if sigma is not None:
        scenario = scenario.replace_observer("proposed", sigma=sigma)
    law = scenario_law(scenario, controller)
    f = paper_rhs(scenario.arm("actual"), law, scenario.reference, scenario.disturbance)
    q0, dq0 = np.array(scenario.q0), np.array(scenario.dq0)
    x0 = np.concatenate([q0, dq0, law.initial_state(q0, dq0)])
    grid = scenario.time_grid[:301]
    ref = solve_ivp(f, (0.0, grid[-1]), x0, "LSODA", t_eval=grid, rtol=1e-10, atol=1e-12)
    assert ref.success and run.success
    assert np.abs(ref.y[:7] - run.q[:, : grid.size]).max() < 1e-8


def paper_arm_scenario(folder: Path) -> Path:
    """The paper's scenario with its arm as the two URDFs of tests/data (gravity -y)."""
    text = paper_toml_text()
    plant = (
        f'[plant]\nrobot = "{DATA}/paper_arm_nominal.urdf"\ngravity = [0.0, -9.81, 0.0]\n'
        f'[plant.actual]\nurdf = "{DATA}/paper_arm_actual.urdf"\n\n'
    )
    text = text[: text.index("[plant]")] + plant + text[text.index("# Reference per joint") :]
    path = folder / "paper_urdf.toml"
    path.write_text(text)
    return path


def test_paper_arm_as_urdfs_through_simulate(tmp_path) -> None:
    """rms(q1 - q-bar1) of the proposed controller through simulate() on the URDF scenario
    (GenericClosedLoop on Pinocchio) against the built-in arm (FusedClosedLoop on TwoLinkArm):
    1e-3 relative at sigma = 0.1, 0.01, 0.001 (measured 4.4e-9, 1.3e-6, 1.2e-4)."""
    urdf = load_scenario(paper_arm_scenario(tmp_path))
    paper = load_scenario()
    assert urdf.robot is not None and urdf.n == 2 and urdf.nominal is None
    assert (urdf.reference, urdf.disturbance, urdf.q0) == (
        paper.reference,
        paper.disturbance,
        paper.q0,
    )
    nominals = [simulate(s, "nominal") for s in (urdf, paper)]
    for sigma in (0.1, 0.01, 0.001):
        got, want = (
            simulate(s, "proposed", sigma=sigma).metrics(nominal).rms_diff_nominal[0]
            for s, nominal in zip((urdf, paper), nominals, strict=True)
        )
        assert got == pytest.approx(want, rel=1e-3), sigma


#: ``(text, replacement, message)``: a value of the wrong length for the Panda's 7 joints.
WRONG_LENGTHS = [
    (
        "dq = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
        "dq = [0.0, 0.0]",
        "initial.dq must have length n = 7",
    ),
    ("kp = 45.0", "kp = [45.0, 45.0]", "controller.kp must be a number"),
    (
        "frequencies = [0.0, 2.0, 3.0, 5.0]",
        "frequencies = [0.0, 2.0, 3.0, 5.0]\nalpha_poles = [-1, -1]",
        "observer.internal_model.alpha_poles must have nu = 7 entries",
    ),
    (
        "# [plant.actual]",
        "[plant.actual]\narmature = [0.1, 0.2]",
        "plant.actual.armature must have one entry per joint (7)",
    ),
]


@pytest.mark.parametrize(("old", "new", "message"), WRONG_LENGTHS)
def test_wrong_lengths_for_n_are_one_line_and_exit_2(capsys, tmp_path, old, new, message) -> None:
    path = robot_scenario_file(tmp_path, "panda", edit=lambda text: text.replace(old, new, 1))
    assert main(["simulate", "--scenario", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and message in err


def test_one_reference_entry_too_few(capsys, tmp_path) -> None:
    def drop_first(text: str) -> str:
        first = text.index("[[reference]]")
        return text[:first] + text[text.index("[[reference]]", first + 1) :]

    path = robot_scenario_file(tmp_path, "panda", edit=drop_first)
    for command in ("simulate", "loop", "report"):
        assert main([command, "--scenario", str(path)]) == 2
        err = capsys.readouterr().err
        assert err == "imdob: error: reference must have one entry per joint (7), got 6\n"
