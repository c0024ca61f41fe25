"""``imdob scenario``: the template dumps (paper and robots) and ``--robot``'s bad input."""

from __future__ import annotations

import tomllib

import pytest

from imdob.cli import main


def run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_paper_dump_is_a_template_named_after_its_file(capsys):
    code, out, err = run(capsys, "scenario")
    assert code == 0 and err == ""
    data = tomllib.loads(out)
    assert "name" not in data and "description" not in data  # commented out
    assert '# name = "paper"' in out and "named after the file itself" in out


@pytest.mark.parametrize(("robot", "n"), [("panda", 7), ("ur5", 6)])
def test_robot_dump_parses_with_one_entry_per_joint(capsys, robot, n):
    pytest.importorskip("pinocchio")
    code, out, _ = run(capsys, "scenario", "--robot", robot)
    assert code == 0
    data = tomllib.loads(out)
    assert data["plant"]["robot"] == robot
    assert len(data["reference"]) == n and len(data["disturbance"]) == n
    assert len(data["initial"]["q"]) == n


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--robot", "pandas"], "--robot must be one of 'panda', 'ur5' or the path of a URDF"),
        (["--robot", "/no/such.urdf"], "--robot must be an existing URDF file"),
        (["--robot", "panda", "--scenario", "x.toml"], "--robot must not be given with --scenario"),
    ],
)
def test_bad_robot_is_one_line_exit_2(capsys, args, message):
    pytest.importorskip("pinocchio")
    code, out, err = run(capsys, "scenario", *args)
    assert code == 2 and out == ""
    assert err.startswith("imdob: error: " + message) and err.count("\n") == 1


def test_every_command_reads_its_scenario_through_the_common_options():
    """``--robot`` and ``--scenario`` are honoured by every command: no command module loads a
    scenario itself (``imdob lmi --robot ur5`` once analysed the paper's arm)."""
    import ast
    from pathlib import Path

    import imdob.cli

    for path in Path(imdob.cli.__file__).parent.glob("*.py"):
        if path.name == "common.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "load_scenario":
                raise AssertionError(f"{path.name}: load_scenario(...), not the common options")


def test_lmi_on_a_robot_analyses_the_robot(capsys):
    pytest.importorskip("pinocchio")
    import json

    code, out, _ = run(
        capsys, "lmi", "--robot", "ur5", "--no-scale", "--samples", "8", "--dense", "16", "--json"
    )
    assert code == 0
    data = json.loads(out)
    assert data["n"] == 6 and "joint limits" in data["description"]
