"""Writing the report never loses a user's file: its own folder only, atomic, clean on signals."""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest
from matplotlib.figure import Figure

import imdob.report.build as build
from imdob.cli import main
from imdob.errors import InputError
from imdob.report.build import MARKER, build_report
from imdob.report.document import Image, Paragraph
from imdob.report.sections import SectionOutput
from imdob.scenario.model import load_scenario

PAPER = load_scenario()


def _quick(scenario: object, context: object) -> SectionOutput:
    fig = Figure()
    fig.add_subplot().plot([0.0, 1.0])
    blocks = (Paragraph("quick"), Image("figures/quick.png", "a line"))
    return SectionOutput(blocks, {"x": 1}, {"quick": fig})


@pytest.fixture
def quick(monkeypatch: pytest.MonkeyPatch) -> None:
    """One small section instead of the six (the writing is what these tests are about)."""
    monkeypatch.setattr(build, "SECTIONS", (("quick", "1. Quick", _quick),))


def _tree(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def test_a_folder_with_other_files_is_refused_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("mine", encoding="utf-8")

    def never(scenario: object, context: object) -> None:
        raise AssertionError("a stage ran")

    monkeypatch.setattr(build, "SECTIONS", (("never", "1. Never", never),))
    assert main(["report", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(
        "imdob: error: --out must be a new or empty folder, or one an earlier imdob report "
        f"wrote (it holds {MARKER}), got "
    )
    assert "first 'notes.txt'" in err[0]
    assert _tree(tmp_path) == ["mine", "mine/notes.txt"]  # untouched, no hidden folder


def test_the_report_marks_its_folder_and_replaces_only_that(quick, tmp_path: Path) -> None:
    out = tmp_path / "rep"
    first = build_report(PAPER, out)
    assert first.files == (MARKER, "figures/quick.png", "report.html", "report.md", "results.json")
    listed = [
        line for line in (out / MARKER).read_text("utf-8").splitlines() if not line.startswith("#")
    ]
    assert listed == ["figures/quick.png", "report.html", "report.md", "results.json"]
    (out / "report.md").write_text("old", encoding="utf-8")
    build_report(PAPER, out)  # its own folder: replaced
    assert (out / "report.md").read_text("utf-8") != "old"
    (out / "figures" / "mine.png").write_bytes(b"mine")
    with pytest.raises(InputError, match=r"'figures/mine\.png' is not the report's"):
        build_report(PAPER, out)
    assert (out / "figures" / "mine.png").read_bytes() == b"mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


def test_an_empty_folder_is_used(quick, tmp_path: Path) -> None:
    out = tmp_path / "empty"
    out.mkdir()
    build_report(PAPER, out)
    assert (out / "report.md").is_file() and (out / MARKER).is_file()


@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o755), (0o077, 0o700), (0o002, 0o775)])
def test_folders_get_the_umask_mode(quick, tmp_path: Path, umask: int, mode: int) -> None:
    previous = os.umask(umask)
    try:
        build_report(PAPER, tmp_path / "rep")
    finally:
        os.umask(previous)
    for folder in (tmp_path / "rep", tmp_path / "rep" / "figures"):
        assert stat.S_IMODE(folder.stat().st_mode) == mode, folder
    assert stat.S_IMODE((tmp_path / "rep" / "report.md").stat().st_mode) == 0o666 & ~umask


def test_a_grid_too_coarse_for_the_metrics_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = tmp_path / "coarse.toml"
    scenario.write_text("[simulation]\nsamples = 2\n", encoding="utf-8")
    out = tmp_path / "rep"
    assert main(["report", "--scenario", str(scenario), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "simulation.samples must give 8 samples per period" in err and "got 2" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["coarse.toml"]


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_mid_report_leaves_no_partial_folder(tmp_path: Path, signum: int) -> None:
    """The report runs in a child process; the signal arrives while its temporary folder
    exists. The child removes the folder and exits 130, the previous report stays."""
    parent = tmp_path / "reports"
    parent.mkdir()
    previous = parent / "rep"
    previous.mkdir()
    (previous / "report.md").write_text("previous", encoding="utf-8")
    (previous / MARKER).write_text("report.md\n", encoding="utf-8")
    child = subprocess.Popen(
        [sys.executable, "-m", "imdob", "report", "--out", str(previous), "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a shell's background job (CI's, for one) ignores SIGINT and a child inherits that;
        # a user's terminal delivers it: restore the default, as a terminal has it
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 60
    while not any(p.name.startswith(".rep.") for p in parent.iterdir()):
        assert child.poll() is None and time.monotonic() < deadline, "no temporary folder seen"
        time.sleep(0.02)
    time.sleep(0.5)  # well inside the stages
    child.send_signal(signum)
    _, err = child.communicate(timeout=60)
    assert child.returncode == 130, err
    assert err.strip() == "imdob: interrupted"
    assert _tree(parent) == ["rep", f"rep/{MARKER}", "rep/report.md"]
    assert (previous / "report.md").read_text("utf-8") == "previous"


def test_the_sigterm_handler_is_restored(quick, tmp_path: Path) -> None:
    before = signal.getsignal(signal.SIGTERM)
    build_report(PAPER, tmp_path / "rep")
    assert signal.getsignal(signal.SIGTERM) is before
