"""imdob.digital.text: the text of ``imdob digital`` is the typed analysis's and run's.

Numbers are read from the :class:`~imdob.digital.analysis.DigitalAnalysis` (or planted in one
field with :func:`dataclasses.replace`) and looked for on the line that names them.
"""

from __future__ import annotations

import dataclasses

import pytest

from imdob.digital.analysis import digital_analysis
from imdob.digital.linear import Boundary
from imdob.digital.simulate import simulate_digital
from imdob.digital.text import digital_text, period_text, run_text
from imdob.scenario.digital import DigitalSettings
from imdob.scenario.model import load_scenario

#: 20 kHz (the paper's proposed loop needs about 151 kHz: its verdict line says UNSTABLE, Chen's
#: says stable, so both kinds of line are checked).
SETTINGS = DigitalSettings(sample_period=1 / 20_000)


@pytest.fixture(scope="module")
def analysis():
    return digital_analysis(load_scenario(), SETTINGS, curves=False)


def test_each_controller_line_is_its_verdict_and_limit(analysis):
    text = digital_text(analysis)
    lines = text.splitlines()
    assert lines[0].endswith(f"{SETTINGS.sample_rate:g} Hz, zoh, delay 0, exact sensors")
    for name, boundary in analysis.limits.items():
        assert f"  {analysis.verdict(name)}" in lines
        assert f"  {name:<22} {period_text(boundary.value)}" in lines
    for i, boundary in enumerate(analysis.joint_limits):
        assert f"  proposed, joint {i + 1} alone {period_text(boundary.value)}" in lines


def test_planted_sigma_min_and_notch(analysis):
    notch = dataclasses.replace(
        analysis.notches[0], continuous=1.25e-3, digital={o.name: None for o in analysis.observers}
    )
    planted = dataclasses.replace(
        analysis,
        sigma_min=Boundary("sigma", 0.012345, "found", "a planted reason"),
        notches=(notch, *analysis.notches[1:]),
        notes=("a planted note",),
    )
    text = digital_text(planted)
    sigma = analysis.sigma
    assert (
        f"sigma_min at 20000 Hz: 0.01235 (a planted reason; this scenario: sigma = {sigma:g})"
    ) in text.splitlines()
    first = next(x for x in text.splitlines() if x.startswith(f"  w = {notch.frequency:<6g}"))
    assert first.split()[3:] == ["1.250e-03", *["unstable"] * len(analysis.observers)]
    assert text.endswith("note: a planted note")


def test_run_text_quotes_the_runs_metrics():
    scenario = load_scenario().replace(t_final=0.2)
    run = simulate_digital(scenario, SETTINGS, "chen")
    m = run.metrics()
    text = run_text(run)
    assert text.splitlines()[0] == (f"sampled-data run (chen, {run.t.size} samples): {run.message}")
    assert ", ".join(f"{x:.3g}" for x in m.ss_max_error) in text
    assert "rms torque [N m] " + ", ".join(f"{x:.3g}" for x in m.rms_torque) in text


def test_period_text():
    assert period_text(2e-4) == "0.0002 s (5000 Hz)"
    assert period_text(0.0) == "0 (unstable)"
    assert period_text(None) == "none found"
