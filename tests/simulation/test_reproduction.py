"""reproduce_paper: the runs of Section V, the table against the paper, Figs. 2-7."""

from __future__ import annotations

import importlib.util
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from imdob.cli.common import to_jsonable
from imdob.errors import SimulationError
from imdob.scenario.model import paper_toml_text, scenario_from_mapping
from imdob.simulation.reproduction import (
    PAPER_RMS_DIFF,
    PAPER_STEADY_STATE,
    PaperReproduction,
    reproduce_paper,
)

ROOT = Path(__file__).resolve().parents[2]
#: Section V as docs/theory.md restates it, typed here (not read from imdob): rms(q1 - q-bar1) per
#: sigma.
PAPER_RMS = {0.1: 5.34e-4, 0.01: 4.19e-5, 0.001: 2.63e-6}


def test_paper_values_are_the_papers() -> None:
    """The numbers the reproduction compares against are Section V's, and its slope is the
    least-squares slope of log10 rms against log10 sigma: for three equally spaced points
    that is (y_3 - y_1) / (x_3 - x_1) = log10(5.34e-4 / 2.63e-6) / 2 = 1.1538."""
    assert PAPER_RMS_DIFF == PAPER_RMS
    assert PAPER_STEADY_STATE == {"proposed": 2e-5, "chen": 5e-4}  # "about 25x"
    assert PaperReproduction.paper_ratio() == pytest.approx(25.0, rel=1e-15)
    assert np.log10(5.34e-4 / 2.63e-6) / 2 == pytest.approx(1.1538, abs=1e-4)


@pytest.fixture(scope="module")
def rep() -> PaperReproduction:
    return reproduce_paper()


def test_runs_and_numbers(rep: PaperReproduction) -> None:
    assert list(rep.proposed) == [0.1, 0.01, 0.001] and list(rep.alpha) == [-0.5, -1.0, -2.0]
    assert rep.alpha[-1.0] is rep.proposed[0.1]  # the default alpha is not simulated twice
    assert rep.main_sigma == 0.001 and not rep.failures
    d = rep.to_dict()
    rms = [r["proposed"] for r in d["rms_diff_q1"]]
    assert rms == sorted(rms, reverse=True)
    assert [r["paper"] for r in d["rms_diff_q1"]] == list(PAPER_RMS.values())
    # Same order of magnitude as the paper's numbers (alpha is not in the paper).
    for r in d["rms_diff_q1"]:
        assert 0.1 < r["proposed"] / r["paper"] < 10
    slope = np.polyfit(np.log10([0.1, 0.01, 0.001]), np.log10(rms), 1)[0]
    assert d["slope"]["proposed"] == pytest.approx(slope)
    # closed form for three equally spaced log10 sigma (test_paper_values_are_the_papers)
    assert d["slope"]["paper"] == pytest.approx(np.log10(5.34e-4 / 2.63e-6) / 2, rel=1e-12)
    ss = d["steady_state"]
    assert ss["chen"] == pytest.approx(max(rep.chen.metrics().ss_max_error))
    assert ss["proposed"][0]["ratio"] == pytest.approx(ss["chen"] / ss["proposed"][0]["value"])
    assert set(d["runs"]) == {
        "nominal",
        "ct",
        "chen",
        *(f"proposed_sigma_{s:g}" for s in (0.1, 0.01, 0.001)),
        *(f"proposed_alpha_{a:g}" for a in (-0.5, -1.0, -2.0)),
    }
    assert all(run["success"] for run in d["runs"].values())
    # Faster p_alpha (roots further left) makes q closer to q-bar at the same sigma.
    alpha = [r["rms_diff_q1"] for r in d["alpha_sensitivity"]["runs"]]
    assert alpha == sorted(alpha, reverse=True)
    json.dumps(to_jsonable(d), allow_nan=False)


def test_table_states_windows_and_paper_values(rep: PaperReproduction) -> None:
    table = rep.table()
    for text in ("5.34e-04", "4.19e-05", "2.63e-06", "windows:", "[5, 10] s", "10001"):
        assert text in table
    assert "whole horizon [0, 10] s, 10001 samples" in table
    assert "second half [5, 10] s, 5001 samples" in table
    assert "all roots of p_alpha at -0.5" in table and "2.00e-05" in table


def test_figures_have_the_papers_axes(rep: PaperReproduction, tmp_path: Path) -> None:
    figures = rep.plot()
    assert list(figures) == [
        "fig2_nominal",
        "fig3_disturbance",
        "fig4_computed_torque",
        "fig5_proposed",
        "fig6_sigma",
        "fig7_chen",
    ]
    assert all(isinstance(f, Figure) for f in figures.values())
    assert figures["fig3_disturbance"].axes[0].get_ylabel() == "Disturbance Torque [N m]"
    assert figures["fig6_sigma"].axes[0].get_ylim() == (-5e-5, 5e-5)
    legend = [t.get_text() for t in figures["fig7_chen"].axes[0].get_legend().get_texts()]
    assert legend[2:] == ["e1 Chen's controller", "e2 Chen's controller"]
    low, high = figures["fig4_computed_torque"].axes[0].get_ylim()
    assert low <= -0.6 and high >= max(1.2, rep.ct.q.max())  # paper's axis, widened if needed
    paths = rep.write_figures(tmp_path)
    assert [p.name for p in paths] == [f"{name}.png" for name in figures]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in paths)


def test_analysis_script(rep: PaperReproduction, tmp_path: Path, monkeypatch, capsys) -> None:
    """analysis/reproduce.py loaded from its file and run in process on the module's
    reproduction (the same call on the paper scenario, made once for this module): its options,
    its table and its six figures."""
    spec = importlib.util.spec_from_file_location("reproduce", ROOT / "analysis" / "reproduce.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    calls = []

    def reproduced(scenario):
        calls.append(scenario)
        return rep

    monkeypatch.setattr(script, "reproduce_paper", reproduced)
    assert script.main(["--out", str(tmp_path)]) == 0
    assert [c.name for c in calls] == [rep.scenario.name]
    out = capsys.readouterr().out
    assert "rms(q1 - q-bar1)" in out and "windows:" in out
    assert len(list(tmp_path.glob("fig*.png"))) == 6


def test_a_diverging_run_is_kept_with_its_time_and_left_out_of_numbers_and_figures() -> None:
    # Actual arm about 4x the model: beyond the proposed observer's inertia-ratio limit.
    data = tomllib.loads(paper_toml_text())
    data["plant"]["actual"].update(m1=12.0, m2=8.0, I1=2.5, I2=1.6)
    data["simulation"].update(t_final=1.0, samples=501)
    rep = reproduce_paper(
        scenario_from_mapping(data), sigmas=(0.01, 0.001), alpha_roots=(-1.0,), alpha_sigma=0.01
    )
    failed = rep.failures
    assert set(failed) == {"proposed_sigma_0.01", "proposed_sigma_0.001", "proposed_alpha_-1"}
    for run in failed.values():
        assert run.outcome == "diverged" and 0 < run.t_failure < 1.0
        assert run.t.size < 501 and run.message.startswith("diverged at t = ")
    assert rep.rms_diff(rep.proposed[0.01]) is None and rep.slope() is None
    assert rep.ratio(rep.proposed[0.01]) is None
    assert rep.steady_state(rep.chen) > 0  # Chen's observer finishes
    d = rep.to_dict()
    assert d["rms_diff_q1"][0]["failed"] == {
        "outcome": "diverged",
        "t_failure": failed["proposed_sigma_0.01"].t_failure,
        "message": failed["proposed_sigma_0.01"].message,
    }
    assert all(r["ratio"] is None for r in d["steady_state"]["proposed"])
    assert d["runs"]["proposed_sigma_0.01"]["rms_error"] is None
    json.dumps(to_jsonable(d), allow_nan=False)  # no NaN stands in for a missing number
    assert "proposed_sigma_0.01: diverged at t =" in rep.table()
    figures = rep.plot()
    assert "fig5_proposed" not in figures and "fig6_sigma" not in figures
    assert {"fig2_nominal", "fig3_disturbance", "fig4_computed_torque", "fig7_chen"} <= set(figures)
    omitted = rep.omitted_figures()
    assert set(omitted) == {"fig5_proposed", "fig6_sigma"}
    assert "proposed (sigma = 0.001) diverged at t = " in omitted["fig5_proposed"]


def test_a_nominal_run_that_does_not_finish_stops_the_reproduction() -> None:
    """Without q-bar nothing can be compared: that one is an error (with its time)."""
    data = tomllib.loads(paper_toml_text())
    data["simulation"].update(t_final=1.0, samples=501)
    with pytest.raises(SimulationError, match=r"at t = 0 s: the nominal run failed at t = 0 s"):
        reproduce_paper(scenario_from_mapping(data), sigmas=(0.1,), rtol=1e-16, atol=1e-22)
