"""No command loses a file a user puts into its output while it runs (issue 23, section 1).

Every command that writes (``report --out``, ``loop --out``, ``simulate --out``, ``lmi
--certificate``, ``campaign --out``) checks the target again at the moment of replacing. The
race is simulated by hooks: a user's file is dropped into the target after the work and
before the write (``late``: before the second check) or after that check, at the very moment
the file is put in place (``at_link``). Either the user's file survives next to the new output,
or the command refuses with one line and exit 2 and nothing of the user's is lost.
Interrupted writes leave the folder as it was (no output without its manifest, no empty
folder).
"""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import pytest
from figures_not_drawn import figures_not_drawn  # noqa: F401 (a fixture)

import imdob._io as io_module
import imdob.cli.common as common
import imdob.report.build as build
from imdob.cli import main
from imdob.errors import InputError
from imdob.report.build import MARKER
from imdob.report.document import Paragraph
from imdob.report.sections import SectionOutput

MINE = "my own data\n"

# which files are written and kept, not what the figures show
pytestmark = pytest.mark.usefixtures("figures_not_drawn")


def run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def _tree(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def _drop_at_link(monkeypatch, name: str | None = None) -> list[Path]:
    """At the moment a file is linked into place, a user's file of that name (or ``name`` in
    the same folder) appears first."""
    original = io_module._link_new
    dropped: list[Path] = []

    def link(tmp, path, may_replace):
        target = Path(path) if name is None else Path(path).parent / name
        if not dropped:
            target.write_text(MINE)
            dropped.append(target)
        return original(tmp, path, may_replace)

    monkeypatch.setattr(io_module, "_link_new", link)
    return dropped


# ------------------------------------------------------------------ simulate and loop
COMMANDS = [
    (["simulate", "--controller", "nominal"], "trajectory.csv"),
    (["loop"], "loop.json"),
    (["loop"], "figures/loop_nyquist.png"),
]


@pytest.mark.parametrize(("args", "name"), COMMANDS)
@pytest.mark.parametrize("moment", ["late", "at_link"])
def test_a_file_of_the_same_name_that_appears_during_the_run_is_kept(
    capsys, monkeypatch, tmp_path, args, name, moment
):
    out = tmp_path / "out"
    target = out / name
    if moment == "late":  # after the work, before write_outputs checks again
        original = common.claim_outputs
        calls = []

        def claim(option, folder, files):
            calls.append(files)
            if len(calls) == 2:  # the check at the moment of writing
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_text(MINE)
            return original(option, folder, files)

        monkeypatch.setattr(common, "claim_outputs", claim)
    else:
        original_link = io_module._link_new

        def link(tmp, path, may_replace):
            if Path(path) == target:
                target.write_text(MINE)
            return original_link(tmp, path, may_replace)

        monkeypatch.setattr(io_module, "_link_new", link)
    code, stdout, err = run(capsys, *args, "--out", str(out))
    assert code == 2 and stdout == "" and err.count("\n") == 1, err
    assert "must not hold files imdob did not write" in err and repr(name) in err
    assert target.read_text() == MINE
    # nothing else is left: not the other outputs, not a manifest naming the user's file
    assert _tree(out) == sorted({name, *(str(p) for p in Path(name).parents if str(p) != ".")})


@pytest.mark.parametrize(("args", "name"), COMMANDS[:2])
def test_another_file_that_appears_during_the_run_is_left_alone(
    capsys, monkeypatch, tmp_path, args, name
):
    out = tmp_path / "out"
    dropped = _drop_at_link(monkeypatch, "notes.txt")
    code, _, err = run(capsys, *args, "--out", str(out))
    assert code == 0, err
    assert dropped and dropped[0].read_text() == MINE
    listed = (out / common.OUTPUTS_MANIFEST).read_text().splitlines()
    assert name in listed and "notes.txt" not in listed


@pytest.mark.parametrize(("args", "name"), COMMANDS[:2])
@pytest.mark.parametrize("existing", [False, True])
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_write_leaves_the_folder_as_it_was(
    capsys, monkeypatch, tmp_path, args, name, existing, signum
):
    """SIGINT or SIGTERM right after the first output is in place: no output without a
    manifest, no empty folder, the user's files kept."""
    out = tmp_path / "out"
    if existing:
        out.mkdir()
        (out / "notes.txt").write_text(MINE)
    before = _tree(out) if existing else None
    original = io_module.write_atomic

    def interrupted(path, write, **kwargs):
        if Path(path).name != common.OUTPUTS_MANIFEST:
            original(path, write, **kwargs)  # the first output is written, then ...
            os.kill(os.getpid(), signum)
            return path
        return original(path, write, **kwargs)

    monkeypatch.setattr(common, "write_atomic", interrupted)
    code, _, err = run(capsys, *args, "--out", str(out))
    assert code == 130 and err.strip() == "imdob: interrupted"
    if existing:
        assert _tree(out) == before
    else:
        assert not out.exists()


def test_an_interrupted_write_keeps_the_earlier_outputs_listed(capsys, monkeypatch, tmp_path):
    out = tmp_path / "out"
    assert run(capsys, "simulate", "--controller", "nominal", "--out", str(out))[0] == 0
    original = io_module.write_atomic

    def interrupted(path, write, **kwargs):
        if Path(path).name == "loop.json":
            os.kill(os.getpid(), signal.SIGINT)
        return original(path, write, **kwargs)

    monkeypatch.setattr(common, "write_atomic", interrupted)
    assert run(capsys, "loop", "--out", str(out))[0] == 130
    assert (out / common.OUTPUTS_MANIFEST).read_text().splitlines() == ["trajectory.csv"]
    assert _tree(out) == [common.OUTPUTS_MANIFEST, "trajectory.csv"]


# ------------------------------------------------------------------ lmi --certificate
@pytest.mark.parametrize("existing", [False, True])
def test_lmi_certificate_keeps_a_file_that_appears_during_the_search(
    capsys, monkeypatch, tmp_path, existing
):
    path = tmp_path / "cert.npz"
    if existing:  # an earlier certificate, which the user replaces by a file of their own
        assert run(capsys, "lmi", "--no-scale", "--certificate", str(path))[0] == 0
    original = io_module._link_new

    def link(tmp, target, may_replace):
        Path(target).unlink(missing_ok=True)
        Path(target).write_text(MINE)
        return original(tmp, target, may_replace)

    monkeypatch.setattr(io_module, "_link_new", link)
    code, out, err = run(capsys, "lmi", "--no-scale", "--certificate", str(path))
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "appeared there while the search ran" in err
    assert path.read_text() == MINE
    assert _tree(tmp_path) == ["cert.npz"]


def test_lmi_certificate_replaced_while_being_checked_keeps_the_users_file(
    capsys, monkeypatch, tmp_path
):
    """The old certificate is moved aside and checked there; a file the user puts at the
    name during that check is kept, and the old certificate is not put over it."""
    import imdob.cli.lmi as lmi

    path = tmp_path / "cert.npz"
    assert run(capsys, "lmi", "--no-scale", "--certificate", str(path))[0] == 0
    original = lmi._is_certificate

    def checking(p):
        if Path(p) != path:  # the file moved aside
            path.write_text(MINE)
        return original(p)

    monkeypatch.setattr(lmi, "_is_certificate", checking)
    code, out, err = run(capsys, "lmi", "--no-scale", "--certificate", str(path))
    assert code == 2 and out == "" and err.count("\n") == 1
    assert path.read_text() == MINE
    assert _tree(tmp_path) == ["cert.npz"]


# ------------------------------------------------------------------ report --out
def _quick(scenario: object, context: object) -> SectionOutput:
    return SectionOutput((Paragraph("quick"),), {"x": 1}, {})


@pytest.fixture
def quick(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(build, "SECTIONS", (("quick", "1. Quick", _quick),))


def _previous_report(folder: Path) -> None:
    folder.mkdir(parents=True)
    (folder / "report.md").write_text("previous", encoding="utf-8")
    (folder / MARKER).write_text("report.md\n", encoding="utf-8")


@pytest.mark.parametrize("moment", ["during_build", "before_rename", "after_second_check"])
@pytest.mark.parametrize("added", ["notes.txt", "figures/mine.png", "sub/deep/notes.txt"])
def test_report_keeps_a_file_added_while_it_builds(
    quick, capsys, monkeypatch, tmp_path, moment, added
):
    target = tmp_path / "rep"
    _previous_report(target)

    def drop() -> None:
        (target / added).parent.mkdir(parents=True, exist_ok=True)
        (target / added).write_text(MINE)

    if moment == "during_build":
        original_stages = build._run_stages

        def stages(*args, **kwargs):
            result = original_stages(*args, **kwargs)
            drop()
            return result

        monkeypatch.setattr(build, "_run_stages", stages)
    else:
        original_fresh = build._fresh_folder

        def fresh(parent, prefix):
            if ".old." in prefix:  # the replacement is under way
                drop()
            return original_fresh(parent, prefix)

        if moment == "before_rename":
            monkeypatch.setattr(build, "_fresh_folder", fresh)
        else:  # after the second check, just before the rename of the old folder
            original_check = build.check_replaceable
            calls: list[Path] = []

            def check(path):
                original_check(path)
                calls.append(path)
                if len(calls) == 2:
                    drop()

            monkeypatch.setattr(build, "check_replaceable", check)
    code, out, err = run(capsys, "report", "--out", str(target), "--quiet")
    assert code == 2 and out == "" and err.count("\n") == 1, err
    assert (target / added).read_text() == MINE
    assert (target / "report.md").read_text() == "previous"
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]  # no temporary or .old folder


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_the_replacement_leaves_a_whole_folder(
    quick, capsys, monkeypatch, tmp_path, signum
):
    """A signal between the two renames is acted on after them: the new report is in place,
    no old or temporary folder is left, and the command says it was interrupted."""
    target = tmp_path / "rep"
    _previous_report(target)
    original = build._fresh_folder

    def fresh(parent, prefix):
        if ".old." in prefix:
            os.kill(os.getpid(), signum)
        return original(parent, prefix)

    monkeypatch.setattr(build, "_fresh_folder", fresh)
    code, _, err = run(capsys, "report", "--out", str(target), "--quiet")
    assert code == 130 and err.strip() == "imdob: interrupted"
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]
    assert (target / "report.md").read_text() != "previous" and (target / MARKER).is_file()


def test_report_without_additions_still_replaces_its_folder(quick, capsys, tmp_path):
    target = tmp_path / "rep"
    _previous_report(target)
    assert run(capsys, "report", "--out", str(target), "--quiet")[0] == 0
    assert (target / "report.md").read_text() != "previous"
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]


@pytest.mark.parametrize("kind", ["report", "empty", "missing"])
def test_report_out_as_a_symbolic_link_is_refused_before_any_work(
    quick, capsys, monkeypatch, tmp_path, kind
):
    real = tmp_path / "real"
    if kind == "report":
        _previous_report(real)
    elif kind == "empty":
        real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real, target_is_directory=True)
    before = _tree(tmp_path)
    monkeypatch.setattr(build, "_run_stages", lambda *a: pytest.fail("the build ran"))
    code, out, err = run(capsys, "report", "--out", str(link), "--quiet")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "--out must not be a symbolic link" in err and str(real) in err
    assert _tree(tmp_path) == before


# ------------------------------------------------------------------ campaign --out
@pytest.mark.slow  # a campaign with its report: about 10 s
def test_campaign_files_that_appear_during_the_run_are_kept(monkeypatch, tmp_path):
    from campaign_files import SMALL, write_campaign

    import imdob.campaign.report as campaign_report
    from imdob.campaign import runner
    from imdob.campaign.execute import ExecutionResult
    from imdob.campaign.report import write_report
    from imdob.campaign.spec import load_campaign
    from imdob.campaign.store import MANIFEST, RESULTS, append_rows, inspect_folder, start_folder
    from imdob.campaign.summary import summarize

    text = SMALL.replace("samples = 3", "samples = 1").replace("mu = [20, 50]", "mu = [50]")
    campaign = load_campaign(write_campaign(tmp_path, text))
    out = tmp_path / "out"
    cols = runner.columns(campaign)
    manifest = {"fingerprint": campaign.fingerprint, "columns": [[c.name, c.kind] for c in cols]}
    # results.csv appears between the check of the folder and the first write
    state = inspect_folder(out, campaign.fingerprint, cols, resume=False)
    out.mkdir()
    (out / RESULTS).write_text(MINE)
    with pytest.raises(InputError, match="appeared after the folder was checked"):
        start_folder(state, manifest, cols)
    assert (out / RESULTS).read_text() == MINE
    (out / RESULTS).unlink()
    # report.md appears while the cases run
    results = start_folder(state, manifest, cols)
    append_rows(results, cols, runner.run_batch(campaign, range(campaign.cases)))
    summary = summarize(campaign, runner_table(results, cols), out)
    execution = ExecutionResult(out, campaign.cases, campaign.cases, campaign.cases, {}, 1.0)
    (out / "report.md").write_text(MINE)
    with pytest.raises(InputError, match=r"'report\.md', which appeared while the campaign ran"):
        write_report(campaign, summary, execution)
    assert (out / "report.md").read_text() == MINE
    (out / "report.md").unlink()
    # ... or at the very moment it is linked into place
    dropped = _drop_at_link(monkeypatch)
    with pytest.raises(InputError, match="which appeared while the campaign ran"):
        write_report(campaign, summary, execution)
    assert dropped[0].read_text() == MINE
    listed = json.loads((out / MANIFEST).read_text())["files"]
    assert str(dropped[0].relative_to(out)) not in listed  # never taken for the campaign's
    dropped[0].unlink()
    monkeypatch.undo()
    # an interrupted report write leaves only files the manifest lists: the next one works
    original = campaign_report.write_text_atomic
    calls = []

    def interrupted(path, text, **kwargs):
        calls.append(path)
        if Path(path).name == "report.html":
            raise KeyboardInterrupt
        return original(path, text, **kwargs)

    monkeypatch.setattr(campaign_report, "write_text_atomic", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_report(campaign, summary, execution)
    monkeypatch.undo()
    previous = json.loads((out / MANIFEST).read_text())["files"]
    assert "report.md" in previous
    files = write_report(campaign, summary, execution, previous=previous)
    assert {"report.md", "report.html", "summary.json"} <= set(files)


def runner_table(results, cols):
    from imdob.campaign.store import load_table

    return load_table(results, cols)
