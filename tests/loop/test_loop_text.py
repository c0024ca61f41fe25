"""imdob.loop.text: the text of ``imdob loop`` is the typed analysis's, field by field.

Each check reads a number from the :class:`~imdob.loop.analysis.LoopAnalysis` (or plants a
distinctive one with :func:`dataclasses.replace`) and finds it, formatted, on the line that
names it: a number taken from the wrong field (another observer's, the JSON's rounded copy,
another joint's) would not be there.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from imdob.loop.analysis import loop_analysis
from imdob.loop.poles import InertiaScale
from imdob.loop.text import loop_text, nyquist_text, scale_text, verdict_nyquist_text
from imdob.scenario.model import load_scenario


@pytest.fixture(scope="module")
def analysis():
    return loop_analysis(load_scenario())


def _line(text: str, start: str, which: int = 0) -> str:
    """Line ``which`` of those of ``text`` that start with ``start`` (after the indentation):
    an observer's label starts its verdict line (0), then its admissible-scale line (1)."""
    return [x for x in text.splitlines() if x.strip().startswith(start)][which]


def _scale(admissible, inadmissible, actual_stable=True, s_max=4.0, rtol=1e-6):
    return InertiaScale("proposed", admissible, inadmissible, s_max, actual_stable, (), rtol)


def test_head_and_verdict_lines_are_each_observers_own(analysis):
    text = loop_text(analysis)
    proposed = analysis.loop.observer("proposed")
    assert text.splitlines()[0] == (
        f"{analysis.loop.label} (scenario paper, sigma = {proposed.sigma:g}, mu = {proposed.mu:g})"
    )
    for obs, poles in analysis.poles.items():
        label = analysis.loop.observer(obs).label
        line = _line(text, label + ":")
        assert f"max Re pole {poles.max_real:.4g} 1/s" in line
        assert ("stable," if poles.stable else "UNSTABLE,") in line
        assert verdict_nyquist_text(analysis, obs) in line


def test_a_planted_value_shows_where_its_field_belongs(analysis):
    """Values no computation gives, planted in one field each."""
    scale = dict(analysis.scale)
    scale["chen"] = _scale(0.4321, 0.4322, actual_stable=False)
    joint = dataclasses.replace(
        analysis.inertia[1],
        limit=dataclasses.replace(analysis.inertia[1].limit, limit=math.inf, limit_eig=7.654321),
    )
    planted = dataclasses.replace(
        analysis,
        scale=scale,
        a_psi_max_real=-123.456,
        fast_pole_error=9.87e-5,
        inertia=(analysis.inertia[0], joint),
        notes=("a planted note",),
    )
    text = loop_text(planted)
    chen = _line(text, analysis.loop.observer("chen").label + ":", 1)
    assert chen.endswith("s < 0.4321 (first pole crossing into Re >= 0, bracketed to 1e-06); "
                         "the actual arm (s = 1) is OUTSIDE")  # fmt: skip
    proposed = _line(text, analysis.loop.observer("proposed").label + ":", 1)
    assert proposed.endswith(scale_text(analysis.scale["proposed"]))
    assert "max Re eig(A_psi) at (M, M-bar) = -123.5" in text
    assert "|sigma lambda_fast - eig(A_psi)| = 9.87e-05" in text
    # joint 2's limit is infinite: inf, its eig limit the planted one; joint 1 keeps its own
    assert "limit inf (Nyquist) / 7.654321 (eig A_psi)" in _line(text, "joint 2:")
    first = analysis.inertia[0]
    assert f"actual {first.ratio:.4f}, limit {first.limit.limit:.6f}" in _line(text, "joint 1:")
    assert text.endswith("note: a planted note")


def test_margin_rows_and_steady_state_peaks(analysis):
    text = loop_text(analysis)
    gm = analysis.gain_margin
    assert f"gain margin {gm:.4g} ({20 * math.log10(gm):.2f} dB;" in text
    assert f"phase margin {analysis.phase_margin:.2f} deg" in text
    for key, p in analysis.predictions.items():
        line = _line(text, f"{key:<22} disturbance:")
        disturbance = ", ".join(f"{x:.3g}" for x in p.peak)
        both = ", ".join(f"{x:.3g}" for x in p.peak_with_reference)
        assert f"disturbance: {disturbance}" in line and line.endswith(f"with reference: {both}")
    window = next(iter(analysis.predictions.values())).window
    assert f"window [{window[0]:g}, {window[1]:g}] s" in text


@pytest.mark.parametrize(
    ("scale", "markdown", "expected"),
    [
        (_scale(None, 0.0), False, "none: not even the nominal arm (s = 0) is stable"),
        (_scale(3.9, None, s_max=3.95), False, "stable for every tested s up to 3.95"),
        (
            _scale(0.5, 0.50001, actual_stable=False),
            True,
            "s < 0.5 (first pole crossing into Re >= 0, bracketed to 1e-06); the actual arm "
            "(s = 1) is **OUTSIDE**",
        ),
        (
            _scale(8.934, 8.935, rtol=1e-4),
            True,
            "s < 8.934 (first pole crossing into Re >= 0, bracketed to 1e-04); the actual arm "
            "(s = 1) is inside",
        ),
    ],
)
def test_scale_text_in_each_case(scale, markdown, expected):
    assert scale_text(scale, markdown=markdown) == expected


@pytest.mark.parametrize(
    ("scale", "expected"),
    [
        (_scale(None, 0.0), "no inertia scale is admissible, not even s = 0"),
        (_scale(3.9, None, s_max=64.0), "stable for every tested inertia scale up to s = 64"),
        (_scale(8.93412, 8.93413), "admissible inertia scale s < 8.934 (s = 1 inside)"),
        (
            _scale(0.5, 0.50001, actual_stable=False),
            "admissible inertia scale s < 0.5 (s = 1 **OUTSIDE**)",
        ),
    ],
)
def test_brief_scale_text_of_the_summary(scale, expected):
    assert scale_text(scale, markdown=True, brief=True) == expected


def test_nyquist_text_marks_a_disagreement():
    assert nyquist_text(True, 0) == "Nyquist agrees"
    assert nyquist_text(None, None, markdown=True) == "Nyquist: not determined"
    assert nyquist_text(False, 2) == "Nyquist DISAGREES: Z = 2"
    assert nyquist_text(False, (1, 0), markdown=True) == "Nyquist **DISAGREES**: Z = [1, 0]"
