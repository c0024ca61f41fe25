"""URDF-arm scenario files and the in-process ``--json`` call shared by the robot tests of
simulation/, loop/ and report/ (``from robot_scenarios import ...``; tests/ is on the path,
pyproject's ``[tool.pytest.ini_options] pythonpath``)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from imdob.cli import main

pytest.importorskip("pinocchio")

from imdob.scenario.robot import robot_template_text

DATA = Path(__file__).parent / "data"
#: The Panda's effort limits [N m] (franka_description, as example-robot-data ships them).
PANDA_EFFORT = (87.0,) * 4 + (12.0,) * 3


def robot_scenario_file(folder: Path, source: str, *, t_final: float = 1.0, edit=None) -> Path:
    """The template scenario of ``source`` over ``t_final`` s (1000 samples per second),
    optionally edited (``edit(text) -> text``), written as ``folder/<robot>.toml``."""
    text = robot_template_text(source)
    text = text.replace("t_final = 10.0", f"t_final = {t_final!r}")
    text = text.replace("samples = 10001", f"samples = {round(1000 * t_final) + 1}")
    path = folder / f"{Path(source).stem}.toml"
    path.write_text(edit(text) if edit else text)
    return path


def cli_json(capsys, *args: str) -> dict:
    """``imdob <args> --json`` in process: exit 0, one JSON line, nothing on stderr."""
    assert main([*args, "--json"]) == 0
    out, err = capsys.readouterr()
    assert err == "" and out.count("\n") == 1
    return json.loads(out)
