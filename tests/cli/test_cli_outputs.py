"""``--out`` of ``simulate`` and ``loop`` never writes over a file imdob did not write, and a
second run into the same folder replaces what the first wrote (issue 14, item 1)."""

from __future__ import annotations

from pathlib import Path

import pytest
from figures_not_drawn import figures_not_drawn  # noqa: F401 (a fixture)

from imdob.cli import main

# which files are written and kept, not what the figures show
pytestmark = pytest.mark.usefixtures("figures_not_drawn")


def run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    ("args", "name"),
    [
        (["simulate", "--controller", "nominal"], "trajectory.csv"),
        (["loop"], "loop.json"),
        (["loop"], "figures/loop_nyquist.png"),
    ],
)
def test_a_users_file_of_the_same_name_is_refused_and_kept(capsys, tmp_path, args, name):
    mine = tmp_path / name
    mine.parent.mkdir(parents=True, exist_ok=True)
    mine.write_text("my own data\n")
    code, out, err = run(capsys, *args, "--out", str(tmp_path))
    assert code == 2 and out == ""
    assert "must not hold files imdob did not write" in err and repr(name) in err
    assert err.count("\n") == 1
    assert mine.read_text() == "my own data\n"


@pytest.mark.slow  # two loop runs with their 6 figures each: about 13 s
def test_runs_into_the_same_folder_replace_their_own_files(capsys, tmp_path):
    other = tmp_path / "notes.txt"
    other.write_text("keep me\n")
    for _ in range(2):
        code, _, err = run(capsys, "simulate", "--controller", "ct", "--out", str(tmp_path))
        assert code == 0, err
        code, _, err = run(capsys, "loop", "--out", str(tmp_path))
        assert code == 0, err
    assert other.read_text() == "keep me\n"
    manifest = (tmp_path / ".imdob-outputs").read_text().splitlines()
    assert "trajectory.csv" in manifest and "loop.json" in manifest
    assert all((tmp_path / name).is_file() for name in manifest)
    assert "notes.txt" not in manifest
    assert Path(tmp_path / "trajectory.csv").read_text().startswith("t,q1,q2")


def test_lmi_certificate_never_replaces_a_users_file(capsys, tmp_path):
    mine = tmp_path / "notes.npz"
    mine.write_text("not a certificate\n")
    code, out, err = run(capsys, "lmi", "--no-scale", "--certificate", str(mine))
    assert code == 2 and out == "" and "--certificate must be a new file or a certificate" in err
    assert mine.read_text() == "not a certificate\n"
    own = tmp_path / "cert.npz"
    for _ in range(2):  # imdob's own certificate may be replaced
        code, _, err = run(capsys, "lmi", "--no-scale", "--certificate", str(own))
        assert code == 0, err
