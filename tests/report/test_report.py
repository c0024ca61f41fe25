"""The design report: complete, self-consistent, atomic, for the paper and a second scenario."""

from __future__ import annotations

import json
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest
import sympy as sp
from conftest import REPORT_BUILDS

from imdob.cli import main
from imdob.errors import ReportError
from imdob.exact.typeset import pole_text
from imdob.report.build import ReportResult, build_report
from imdob.scenario.model import load_scenario

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group(REPORT_BUILDS)]

SECOND = """
name = "second"
description = "A different study: other frequencies and gains"

[[disturbance]]
offset = 2.0
sinusoids = [
    { amplitude = 3.0, frequency = 1.5, phase = 0.3 },
    { amplitude = 1.0, frequency = 4.0 },
]

[[disturbance]]
offset = -1.0
sinusoids = [
    { amplitude = 2.0, frequency = 1.5 },
    { amplitude = 2.5, frequency = 4.0, phase = "pi/4" },
]

[controller]
kp = 25.0
kd = 8.0

[observer.internal_model]
mu = 30.0
sigma = 0.01
alpha_poles = [-1, -1.5, -2, -2.5, -3]

[simulation]
t_final = 6.0
samples = 3001
"""

# The actual arm about four times heavier than the model: past the inertia ratio the proposed
# observer's fast loop tolerates (about 1.9, section 3), so every proposed run diverges, while
# computed torque and Chen's observer finish. The report must still be written, and say so.
UNSTABLE = """
name = "unstable"

[plant.actual]
m1 = 12.0
m2 = 8.0
I1 = 2.5
I2 = 1.6

[simulation]
t_final = 3.0
samples = 1501
"""

_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


class _Links(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.external: list[str] = []
        self.images = 0

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.images += tag == "img"
        for name, value in attrs:
            if name in ("src", "href") and value and not value.startswith(("data:", "#")):
                self.external.append(value)


@pytest.fixture(scope="module")
def paper_report(paper_report_build: ReportResult) -> Path:
    """The paper's report, built once for this module and the summary's (tests/conftest.py);
    the two other reports go through the command line."""
    return paper_report_build.out_dir


def _scenario_report(factory: pytest.TempPathFactory, name: str, text: str) -> Path:
    folder = factory.mktemp(name)
    scenario = folder / f"{name}.toml"
    scenario.write_text(text, encoding="utf-8")
    out = folder / "report"
    assert main(["report", "--scenario", str(scenario), "--out", str(out), "--quiet"]) == 0
    return out


@pytest.fixture(scope="module")
def second_report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _scenario_report(tmp_path_factory, "second", SECOND)


@pytest.fixture(scope="module")
def unstable_report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _scenario_report(tmp_path_factory, "unstable", UNSTABLE)


REPORTS = ["paper_report", "second_report", "unstable_report"]


@pytest.mark.parametrize("which", REPORTS)
def test_report_files_are_complete_and_valid(which: str, request: pytest.FixtureRequest) -> None:
    out: Path = request.getfixturevalue(which)
    md = (out / "report.md").read_text(encoding="utf-8")
    linked = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert linked, "the report has figures"
    for rel in linked:
        assert not rel.startswith(("/", "http")), rel
        assert (out / rel).read_bytes()[:8] == _PNG_MAGIC, rel
    figures = {f"figures/{p.name}" for p in (out / "figures").glob("*.png")}
    assert figures == set(linked), "every figure written is referenced, and vice versa"
    for heading in (
        "1. Scenario",
        "2. Internal model",
        "3. Frequency domain",
        "4. Robustness",
        "5. Time domain",
        "6. Digital implementation",
        "7. Observers compared",
        "8. Choices and ambiguities",
        "9. Reproducibility",
    ):
        assert f"## {heading}" in md
    page = (out / "report.html").read_text(encoding="utf-8")
    parser = _Links()
    parser.feed(page)
    parser.close()
    assert parser.external == []
    assert parser.images == len(linked)


@pytest.mark.parametrize("which", REPORTS)
def test_results_json_matches_report_numbers(which: str, request: pytest.FixtureRequest) -> None:
    out: Path = request.getfixturevalue(which)
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    md = (out / "report.md").read_text(encoding="utf-8")
    certificate = results["internal_model"]
    assert certificate["verified"] is True
    assert f"| {certificate['nu']} |" in md
    for pole in certificate["poles"]:  # the report writes 2j where the JSON has SymPy's 2*I
        text = pole_text(sp.sympify(pole["exact"]))
        assert f"| {text} | {pole['multiplicity']} | yes |" in md
    loop = results["frequency_domain"]
    for row in loop["inertia_ratio"]:
        assert f"{row['limit_nyquist']:.7g}" in md
    for name, value in _numbers(results["time_domain"]["table"]):
        assert f"{value:.4g}" in md, name


def _numbers(rows: list[dict]) -> list[tuple[str, float]]:
    out = []
    for row in rows:
        for key, value in row.items():
            if isinstance(value, float):
                out.append((f"{row.get('case', '?')}.{key}", value))
    return out


def test_unstable_design_is_reported_not_a_failed_stage(unstable_report: Path) -> None:
    results = json.loads((unstable_report / "results.json").read_text(encoding="utf-8"))
    md = (unstable_report / "report.md").read_text(encoding="utf-8")
    time_domain = results["time_domain"]
    failed = {name: run for name, run in time_domain["runs"].items() if not run["success"]}
    assert {"proposed_sigma_0.1", "proposed_sigma_0.01", "proposed_sigma_0.001"} <= set(failed)
    assert "ct" not in failed and "chen" not in failed and "nominal" not in failed
    for name, run in failed.items():
        assert run["outcome"] == "diverged" and 0 < run["t_failure"] < 3.0, name
        assert run["rms_error"] is None and run["message"].startswith("diverged at t = ")
        assert f"**{name}**: {run['message']}" in md
        assert f"| diverged at t = {run['t_failure']:.3g} s |" in md  # in place of its numbers
    assert all(r["proposed"] is None for r in time_domain["rms_diff_q1"])
    assert time_domain["steady_state"]["chen"] > 0
    assert "Fig. 5 is not drawn" in md and "Fig. 6 is not drawn" in md
    # The robustness section predicts it: A_psi is not Hurwitz over the configuration set,
    # and the linearised loop at this sigma has a pole in the right half-plane.
    configuration = results["robustness"]["configuration"]
    assert configuration["hurwitz"] is False and configuration["feasible"] is False
    worst = results["frequency_domain"]["closed_loop_max_real_pole"]["proposed"]
    assert worst > 0 and f"largest pole real part at {worst:.4g} 1/s: **UNSTABLE**" in md


def test_condition_15_is_paired_with_the_closed_loop_at_sigma(paper_report: Path) -> None:
    results = json.loads((paper_report / "results.json").read_text(encoding="utf-8"))
    md = (paper_report / "report.md").read_text(encoding="utf-8")
    worst = results["frequency_domain"]["closed_loop_max_real_pole"]["proposed"]
    assert worst < 0
    assert "Condition (15) is a statement for sigma small enough" in md
    assert "sigma = 0.001 the linearised closed loop" in md
    assert f"at {worst:.4g} 1/s: stable" in md
    assert "rms over the whole horizon [0, 10] s, 10001 samples" in md


def test_second_scenario_certificate_uses_its_frequencies(second_report: Path) -> None:
    results = json.loads((second_report / "results.json").read_text(encoding="utf-8"))
    assert results["internal_model"]["exact"]["frequencies"] == ["0", "3/2", "4"]
    assert results["internal_model"]["nu"] == 5
    assert results["scenario"]["kp"] == 25.0


def test_failing_stage_leaves_previous_report_untouched(
    paper_report: Path, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import imdob.report.build as report

    target = tmp_path / "kept"
    target.mkdir()
    (target / "report.md").write_text("previous", encoding="utf-8")
    (target / report.MARKER).write_text("report.md\n", encoding="utf-8")  # a previous report

    def broken(scenario: object, context: object) -> None:
        raise RuntimeError("boom")

    monkeypatch.setattr(report, "SECTIONS", (("broken", "9. Broken", broken),))
    with pytest.raises(ReportError, match=r"9\. Broken.*boom"):
        build_report(load_scenario(), target)
    assert (target / "report.md").read_text(encoding="utf-8") == "previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept"], "no temporary folder left"


def test_bad_scenario_gives_one_line_and_no_output(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[observer.internal_model]\nmu = -3\n", encoding="utf-8")
    out = tmp_path / "out"
    assert main(["report", "--scenario", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["imdob: error: observer.internal_model.mu must be > 0, got -3.0"]
    assert not out.exists()


@pytest.mark.parametrize("where", ["file", "unwritable"])
def test_bad_out_folder_is_one_line_exit_2(
    where: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    out = blocker if where == "file" else blocker / "inside"
    assert main(["report", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("imdob: error: --out must be a"), err
    assert blocker.read_text(encoding="utf-8") == "x"
