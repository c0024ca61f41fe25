"""The report's summary says what its sections say, and every figure of the report reads.

One report build per scenario, shared with the report's other test modules
(tests/conftest.py): the paper's (about 30 s) and a 1 s Panda scenario's with a payload (about
40 s, marked slow). The summary is compared with the
sections twice: its values in ``results.json`` with the sections' data there, and its text in
the Markdown and the HTML with the sections' own text (tables and paragraphs written by the
section builders, not by the summary). Every figure the report saves goes through
``tests/figure_checks.py``: tick labels apart, no empty axes, one legend.
"""

from __future__ import annotations

import dataclasses
import json
import re
from typing import Any

import numpy as np
import pytest
from conftest import REPORT_BUILDS
from figure_checks import figure_problems
from matplotlib.figure import Figure
from matplotlib.text import Text

from imdob.report.build import ReportResult
from imdob.report.summary import report_summary
from imdob.robust.analysis import Refinement, robust_analysis
from imdob.scenario.model import load_scenario

# the reports are built once for the modules of these groups (tests/conftest.py)
pytestmark = pytest.mark.xdist_group(REPORT_BUILDS)


def _read(result: ReportResult) -> tuple[ReportResult, dict[str, Any], str, str]:
    out = result.out_dir
    return (
        result,
        json.loads((out / "results.json").read_text("utf-8")),
        (out / "report.md").read_text("utf-8"),
        (out / "report.html").read_text("utf-8"),
    )


@pytest.fixture(scope="module")
def paper(paper_report_build):
    return _read(paper_report_build)


@pytest.fixture(scope="module")
def panda(robot_report_build):
    return _read(robot_report_build)


REPORTS = ["paper", pytest.param("panda", marks=pytest.mark.slow)]


@pytest.fixture(params=REPORTS)
def report(request):
    return request.getfixturevalue(request.param)


def _section(md: str, number: int) -> str:
    """The Markdown of section ``number`` (``## n. ...`` up to the next ``## ``)."""
    return re.split(r"\n## ", md.split(f"\n## {number}. ", 1)[1], maxsplit=1)[0]


def _summary_rows(md: str) -> list[list[str]]:
    """The cells of the summary table in the Markdown."""
    table = md.split("\n## Summary\n", 1)[1].split("\n## ", 1)[0]
    return [
        [c.strip() for c in line.strip("|").split(" | ")]
        for line in table.splitlines()
        if line.startswith("| ") and not line.startswith("| question")
    ]


def _lines(results: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {line["key"]: line for line in results["summary"]}


def test_summary_comes_first_with_a_line_per_question(report) -> None:
    _, results, md, _ = report
    assert md.index("## Summary") < md.index("## 1. Scenario")
    assert next(iter(results)) == "summary"
    keys = list(_lines(results))
    observers = list(results["frequency_domain"]["verdict"])
    sets = list(results["robustness"])
    assert keys == [
        "poles_certified",
        *(f"loop_stable.{o}" for o in observers),
        *(f"condition_15.{s}" for s in sets),
        "digital",
        *(f"steady_state.{o}" for o in [*observers, "ct"]),
    ]
    rows = _summary_rows(md)
    assert [(r[0], r[1]) for r in rows] == [
        (line["question"], line["verdict"]) for line in results["summary"]
    ]


def test_summary_values_are_the_sections_values(report) -> None:
    _, results, _, _ = report
    lines = _lines(results)
    assert lines["poles_certified"]["values"]["verified"] is results["internal_model"]["verified"]
    fd = results["frequency_domain"]
    for o, verdict in fd["verdict"].items():
        values, scale = lines[f"loop_stable.{o}"]["values"], fd["admissible_scale"][o]
        assert values["stable"] is verdict["stable"]
        assert values["max_real_pole"] == verdict["max_real_pole"]
        for key in ("admissible", "inadmissible", "actual_stable"):
            assert values[key] == scale[key]
        # the observers section's copy of the same verdict agrees too
        assert values["stable"] is results["observers"][o]["stable"]
    for name, r in results["robustness"].items():
        values = lines[f"condition_15.{name}"]["values"]
        assert (values["verified"], values["hurwitz"], values["status"]) == (
            r["verified"],
            r["hurwitz"],
            r["status"],
        )
        impossible = not r["hurwitz"] or r["status"] == "infeasible"
        expected = "found" if r["verified"] else "proved impossible" if impossible else None
        assert values["outcome"] == (expected or "inconclusive")
    a, values = results["digital"]["analysis"], lines["digital"]["values"]
    assert (values["stable"], values["sample_period_limit"], values["sigma_min"]) == (
        a["stable"],
        a["sample_period_limit"],
        a["sigma_min"],
    )
    for o, data in results["observers"].items():
        assert lines[f"steady_state.{o}"]["values"]["ss_max_error"] == data["ss_max_error"]


def test_summary_text_agrees_with_the_sections_text(report) -> None:
    _, results, md, _ = report
    lines = _lines(results)
    poles = _section(md, 2)
    certified = "Pole certificate: **verified**" in poles
    assert certified == lines["poles_certified"]["verdict"].startswith("**verified**")
    loop = _section(md, 3)
    labels = {row[0]: row for row in _summary_rows(md)}
    for o in results["frequency_domain"]["verdict"]:
        verdict = lines[f"loop_stable.{o}"]["verdict"]
        said = verdict.split(";")[0].removesuffix(")")  # "stable (largest ... -4.998 1/s"
        label = lines[f"loop_stable.{o}"]["question"].removeprefix("Continuous coupled loop, ")
        assert f"With {label}: the coupled linear loop is {said}" in loop
        assert label in labels[lines[f"loop_stable.{o}"]["question"]][0]
    robust = _section(md, 4)
    for name in results["robustness"]:
        row = next(r for r in robust.splitlines() if r.startswith(f"| {name} |")).split(" | ")
        hurwitz, common = row[2], row[4]
        outcome = lines[f"condition_15.{name}"]["values"]["outcome"]
        # the table's column: a P_psi on the searched samples; "found": verified on the dense
        # set too (under a time limit a robot's search can stop between the two)
        assert (common == "**yes**") == results["robustness"][name]["feasible"]
        assert (outcome == "found") == results["robustness"][name]["verified"]
        if outcome == "inconclusive" and common == "**yes**":
            assert "searched samples" in lines[f"condition_15.{name}"]["verdict"]
        if hurwitz == "**no**":
            assert outcome == "proved impossible"
    digital = _section(md, 6)
    verdict = lines["digital"]["verdict"]
    a = results["digital"]["analysis"]
    if a["sigma_min"] is not None:
        smallest = re.search(r"stable for sigma >= \*\*([^*]+)\*\*", digital)
        assert smallest is not None
        assert f"smallest stable sigma at {a['sample_rate']:g} Hz is {smallest[1]}" in verdict
    else:
        assert f"At {a['sample_rate']:g} Hz: " in digital and "no sigma is stable" in verdict
    needs = re.search(r"needs (\S+) Hz or more", digital)
    if needs:
        assert verdict.startswith(f"**no**; it needs {needs[1]} Hz")
    compared = _section(md, 7)
    for o in results["observers"]:
        line = lines[f"steady_state.{o}"]
        label = line["question"].removeprefix("Steady-state error, ")
        row = next(r for r in compared.splitlines() if r.startswith(f"| {label} |")).split(" | ")
        assert line["verdict"].removesuffix(" rad").strip("*") == row[6]


def test_summary_links_reach_the_sections(report) -> None:
    _, results, md, page = report
    for line in results["summary"]:
        number = {
            "internal_model": 2,
            "frequency_domain": 3,
            "robustness": 4,
            "digital": 6,
            "observers": 7,
        }[line["section"]]
        title = re.search(rf"\n## ({number}\. [^\n]+)\n", md)[1]  # type: ignore[index]
        slug = re.sub(r"[^\w\- ]", "", title.lower()).replace(" ", "-")
        assert f"[{title}](#{slug})" in md
        anchor = "sec-" + re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-")
        assert f'<a href="#{anchor}">' in page and f'id="{anchor}"' in page


def test_paper_summary_says_what_the_issue_found(paper) -> None:
    """The paper's facts, from issue 22 and docs/theory.md: sigma = 0.001 needs about 151 kHz
    and is unstable at 1 kHz; the poles are certified; the box set has no P_psi."""
    _, results, _, _ = paper
    lines = _lines(results)
    assert lines["poles_certified"]["verdict"].startswith("**verified**")
    assert lines["digital"]["verdict"].startswith("**no**; it needs 1.51e+05 Hz")
    assert lines["condition_15.box"]["values"]["outcome"] == "proved impossible"
    assert lines["condition_15.configuration"]["values"]["outcome"] == "found"


def test_a_set_found_on_its_samples_but_not_verified_is_inconclusive_and_says_so() -> None:
    """A robot's search can stop at its time limit between the searched samples and the
    verification set: the summary must not call that found, and must say which samples hold
    (the paper's configuration set with its verification failed, as such a stop leaves it)."""
    scenario = load_scenario(None)
    r = robust_analysis(scenario, "configuration", scale=False)
    assert r.feasible and r.verified and r.verification is not None
    failed = dataclasses.replace(r.verification, lmi=np.abs(r.verification.lmi) + 1.0)
    stop = Refinement(0, (), (3,), 9.9, "time_limit")
    r = dataclasses.replace(r, verification=failed, refinement=stop)
    _, lines = report_summary(scenario, {"robustness": {"configuration": r}})
    (line,) = lines
    assert line.values["outcome"] == "inconclusive"
    assert line.verdict == (
        f"**inconclusive**: a P_psi holds on the {r.uncertainty.n_samples} searched samples, "
        f"not on the {r.dense.n_samples} verification samples; refinement: {stop.summary}"
    )


def _cut_texts(fig: Figure) -> list[str]:
    """Texts drawn partly outside the figure (a title too long for it: the ur5 report's
    singular-value title lost its end). Call after :func:`figure_problems`, which draws."""
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    inside = fig.bbox.padded(1.0)  # a pixel of anti-aliasing at the edge
    texts: list[Text] = [*fig.texts, *(t for leg in fig.legends for t in leg.get_texts())]
    for ax in fig.axes:  # titles, axis labels, notes, legend entries (not tick labels: those
        # of ticks outside the view are placed outside and never drawn)
        texts += [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label]
        texts += [*ax.texts, *(ax.get_legend().get_texts() if ax.get_legend() else [])]
    if fig._suptitle is not None:
        texts.append(fig._suptitle)
    cut = []
    for t in texts:
        if not t.get_visible() or not t.get_text().strip():
            continue
        box = t.get_window_extent(renderer)
        if not (inside.contains(box.x0, box.y0) and inside.contains(box.x1, box.y1)):
            cut.append(f"text {t.get_text()!r} runs outside the figure")
    return cut


def test_every_figure_reads(report) -> None:
    result, _, _, _ = report
    saved = {p.stem for p in (result.out_dir / "figures").glob("*.png")}
    assert saved == set(result.figures)  # every figure of the report is checked
    problems = {n: figure_problems(fig) + _cut_texts(fig) for n, fig in result.figures.items()}
    assert not {name: p for name, p in problems.items() if p}
