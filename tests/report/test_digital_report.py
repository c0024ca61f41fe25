"""The report section "Digital implementation": blocks of the report's document model, figures
named as the images reference them, JSON-ready data, and the statements it must make."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from imdob._json import to_jsonable
from imdob.report import document
from imdob.report.sections.digital import digital_section
from imdob.scenario.digital import DigitalSettings
from imdob.scenario.model import load_scenario


@pytest.mark.slow
def test_section_for_the_paper_scenario(tmp_path):
    scenario = load_scenario().replace(t_final=2.0, samples=2001)
    part = digital_section(scenario)
    blocks = list(part.blocks)
    assert all(isinstance(b, document.Block.__args__) for b in blocks)  # type: ignore[attr-defined]
    images = [b.path for b in blocks if isinstance(b, document.Image)]
    assert images == [f"figures/{name}.png" for name in part.figures]
    assert set(part.figures) == {"digital_limits", "digital_sweep", "digital_mismatch"}
    (tmp_path / "figures").mkdir()
    for name, fig in part.figures.items():
        fig.savefig(tmp_path / "figures" / f"{name}.png", dpi=60)
    markdown = document.to_markdown(blocks)
    assert "continuous-time" in markdown and "**1000 Hz**" in markdown
    assert "stable for sigma >= **0.1516**" in markdown
    assert "at 0.8 x the run finished, at 1.25 x it diverged at t = " in markdown
    assert "[digital]" in markdown and "sample_rate = 1000.0" in markdown
    document.to_html(blocks, tmp_path, "digital")
    json.dumps(to_jsonable(part.data), allow_nan=False)
    assert part.data["design_sigma"] == pytest.approx(0.23)


@pytest.mark.slow
def test_section_with_a_stable_design_and_real_sensors():
    scenario = (
        load_scenario().replace(t_final=1.0, samples=1001).replace_observer("proposed", sigma=0.3)
    )
    settings = DigitalSettings(
        encoder_resolution=1e-4,
        velocity="difference",
        velocity_cutoff=200.0,
        torque_limits=(40.0, 15.0),
    )
    part = digital_section(scenario, settings=settings)
    markdown = document.to_markdown(list(part.blocks))
    assert "continuous-time" not in markdown  # the settings were given
    assert "sigma = 0.3 (the scenario's)" in markdown
    assert "torque limits 40, 15 N m" in markdown
    noise = [p["rms_torque_noise"] for p in part.data["sweep"]["points"] if p["rms_torque_noise"]]
    assert noise and all(max(v) > 0 for v in noise)


def test_section_for_a_urdf_arm_runs_the_check_and_says_what_it_skipped(tmp_path):
    """The 3-link planar arm at 20 kHz (its [digital] table): the prediction checked on the
    nonlinear arm (stable at 0.8 x, diverging at 1.25 x), the sweep and the mismatch study
    skipped at their estimated cost, with the command to run them."""
    pytest.importorskip("pinocchio")
    from imdob.scenario.robot import robot_template_text

    urdf = Path(__file__).parents[1] / "data" / "three_link_planar.urdf"
    text = robot_template_text(str(urdf)).replace("t_final = 10.0", "t_final = 1.0")
    path = tmp_path / "three.toml"
    path.write_text(
        text.replace("samples = 10001", "samples = 1001") + "[digital]\nsample_rate = 2e4\n"
    )
    part = digital_section(load_scenario(path))
    markdown = document.to_markdown(list(part.blocks))
    assert "**20000 Hz**" in markdown and "stable for sigma >= **0.3144**" in markdown
    assert "Check on the nonlinear arm, sigma = 0.48" in markdown
    assert "at 0.8 x the run finished, at 1.25 x it diverged at t = " in markdown
    runs = part.data["verification"]["runs"]
    assert runs["0.8"]["path"] == "generic" and runs["0.8"]["samples"] > 3000
    assert "The sigma trade-off and the frequency-mismatch study were skipped" in markdown
    assert "imdob digital --sample-rate 20000 --sigma S --simulate proposed" in markdown
    # the cost is a fixed estimate (not this machine's speed): runs x 20001 samples x 120 us
    cost = part.data["study_cost"]
    assert cost["samples"] == 20001 and cost["seconds_per_sample"] == pytest.approx(120e-6)
    assert cost["seconds"] == pytest.approx(cost["runs"] * 20001 * 120e-6) and cost["seconds"] > 30
    assert set(part.figures) == {"digital_limits"} and "sweep" not in part.data
    json.dumps(to_jsonable(part.data), allow_nan=False)


def test_sweep_figure_is_readable():
    """digital_sweep.png (issue 22): tick labels do not overlap, no empty panel (the noise
    panel is left out with exact sensors), one legend for the figure."""
    from figure_checks import figure_problems  # tests/ is on the path (pytest's rootdir)

    from imdob.digital import figures
    from imdob.digital.tradeoff import sigma_sweep
    from imdob.scenario.model import load_scenario

    sweep = sigma_sweep(load_scenario(), DigitalSettings(), [0.137, 0.23, 0.386], t_final=1.0)
    fig = figures.sweep_figure(sweep)
    assert figure_problems(fig, legends=1) == []
    assert len(fig.axes) == 3
