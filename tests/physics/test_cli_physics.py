"""The command line on a scenario whose actual arm is on MuJoCo (issue 20)."""

from __future__ import annotations

import importlib.util
import json
import sys

import pytest

from imdob.cli import main

SCENARIO = """
name = "rough"
[plant.actual]
engine = "mujoco"
[plant.actual.friction]
viscous = [0.3, 0.1]
coulomb = [0.5, 0.2]
"""


@pytest.mark.skipif(importlib.util.find_spec("mujoco") is None, reason="needs MuJoCo")
def test_digital_simulate_states_the_engine(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO, encoding="utf-8")
    assert main(["digital", "--scenario", str(path), "--simulate", "ct", "--t-final", "0.2"]) == 0
    text = capsys.readouterr().out
    line = "actual arm stepped by MuJoCo 4.2.0, integrator implicitfast, time step 0.0001 s"
    assert f"{line} (10 per sample)" in text
    args = ["digital", "--scenario", str(path), "--simulate", "ct", "--t-final", "0.2", "--json"]
    assert main(args) == 0
    run = json.loads(capsys.readouterr().out)["simulation"]
    assert run["engine"] == line.removeprefix("actual arm stepped by ") and run["substeps"] == 10


def test_digital_simulate_without_mujoco_is_one_line_naming_the_extra(
    tmp_path, monkeypatch, capsys
):
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO, encoding="utf-8")
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    assert main(["digital", "--scenario", str(path), "--simulate", "ct"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and 'pip install "imdob[physics]"' in err
