"""``imdob report`` on a URDF arm: a short Panda scenario with a payload, every section written
for the robot (joints, no paper comparison, robustness as a sampled check), in time."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import REPORT_BUILDS

from imdob.report.build import ReportResult
from imdob.report.sections.robustness import ROBOT_TIME_LIMIT

pytest.importorskip("pinocchio")

# the report is built once for the modules of this group (tests/conftest.py)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group(REPORT_BUILDS)]


@pytest.fixture(scope="module")
def report(robot_report_build: ReportResult) -> Path:
    """The report of a 1 s Panda scenario whose actual arm carries 1 kg on the flange (its
    time is the benchmark's, section robot, not a test's)."""
    return robot_report_build.out_dir


def test_report_sections_for_a_robot(report, capsys) -> None:
    out = report
    capsys.readouterr()
    text = (out / "report.md").read_text()
    assert "Arm `panda` from `panda`: 7 joints" in text
    assert "| 4 | panda_joint4 | -3.072 | -0.0698 | 87 | 0 |" in text
    assert "| payload on `panda_link8` | 1 kg, centre of mass (0, 0, 0.05) m" in text
    robustness = text.split("## 4. Robustness")[1].split("## 5.")[0]
    assert "This is a sampled check" in robustness and "for all q" in robustness
    assert "| configuration | 72 / 4096 |" in robustness
    assert "A_psi is Hurwitz on the 4096 sampled configurations and at the worst point" in (
        robustness
    )
    assert "Verdict: " in robustness
    assert "The paper's numbers are for its 2-link arm and are not compared here" in text
    assert "| joint | ct | proposed, sigma = 0.1 | proposed, sigma = 0.01 | Chen |" in text
    assert "Chen's gain** X = c L_7" in text and "d1" not in text.split("## 7.")[1]
    digital = text.split("## 6. Digital implementation")[1].split("## 7.")[0]
    # the template's mu = 50 on the Panda's light wrist: no sigma is stable at 1 kHz
    assert "No sigma is stable at this rate: nothing to simulate." in digital
    results = json.loads((out / "results.json").read_text())
    configuration = results["robustness"]["configuration"]
    assert configuration["n"] == 7 and configuration["hurwitz_samples"] == 4096
    assert configuration["local_search"]["evaluations"] > 3
    # the search for P_psi stops at its time limit (plus one interior-point iteration)
    assert configuration["search"]["seconds"] < ROBOT_TIME_LIMIT + 10
    assert configuration["status"] in {"feasible", "infeasible", "inconclusive"}
    if configuration["verified"]:  # only with a P that holds on all 4096 configurations
        assert configuration["status"] == "feasible" and configuration["verification"]["holds"]
    time_domain = results["time_domain"]
    assert time_domain["alpha_sensitivity"] is None and time_domain["slope"]["paper"] is None
    assert all(r["paper"] is None for r in time_domain["rms_diff_q1"])
    assert len(time_domain["runs"]["chen"]["effort_used"]) == 7
    assert {"time_error.png", "time_diff_nominal.png", "time_torque.png", "loop_nyquist.png"} <= {
        p.name for p in (out / "figures").iterdir()
    }
