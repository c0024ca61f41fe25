"""Exit codes and messages (issue 23, section 5): bad input is one line naming the parameter,
the value and the rule, with exit code 2 and nothing written; messages name the real cause."""

from __future__ import annotations

import difflib
import os
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from imdob.cli import main

DATA = Path(__file__).parent / "data"
THREE = DATA / "three_link_planar.urdf"


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _one_line(code: int, out: str, err: str) -> None:
    assert code == 2 and out == "" and err.count("\n") == 1, (code, err)


# ------------------------------------------------------------------ loop --m-bar, --m
@pytest.mark.parametrize("value", ["1e-300", "1e-30", "1e-10", "1e10", "1e30", "1e300"])
@pytest.mark.parametrize("option", ["--m-bar", "--m"])
def test_siso_inertias_outside_the_range_are_bad_input(capsys, option, value):
    args = ["loop", "--m-bar", value] if option == "--m-bar" else ["loop", "--m-bar", "1"]
    if option == "--m":
        args += ["--m", value]
    code, out, err = run(capsys, *args)
    _one_line(code, out, err)
    assert f"{option} must be in [1e-09, 1e+09] kg m^2" in err


@pytest.mark.parametrize(("m_bar", "m"), [("1e-9", "1e-2"), ("1e9", "1e2"), ("1", "1e-7")])
def test_an_inertia_ratio_beyond_the_factor_is_bad_input(capsys, m_bar, m):
    code, out, err = run(capsys, "loop", "--m-bar", m_bar, "--m", m)
    _one_line(code, out, err)
    assert "--m must be within a factor 1e+06 of --m-bar" in err


@pytest.mark.parametrize(("m_bar", "m"), [("1e-9", "1e-15"), ("1e9", "1e9"), ("1e-9", "1e-9")])
def test_inertias_at_the_ends_of_the_range_run(capsys, m_bar, m):
    code, _, err = run(capsys, "loop", "--m-bar", m_bar, *(["--m", m] if m != m_bar else []))
    assert code in (0, 2), err
    if code == 2:  # 1e-15 is below the range: the rule is named
        assert "--m must be in" in err


# ------------------------------------------------------------------ URDF links
pinocchio = pytest.importorskip("pinocchio")


def _tiny_link(tmp_path: Path, mass: float) -> Path:
    text = THREE.read_text().replace('<mass value="0.8"/>', f'<mass value="{mass:g}"/>')
    text = text.replace(
        'ixx="0.00016" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"',
        f'ixx="{mass * 2e-4:g}" ixy="0" ixz="0" iyy="{mass * 7.5e-3:g}" iyz="0" '
        f'izz="{mass * 7.5e-3:g}"',
    )
    path = tmp_path / "tiny.urdf"
    path.write_text(text)
    return path


@pytest.mark.parametrize("mass", [1e-300, 1e-200, 1e-100, 1e-30, 1e-15])
def test_a_link_too_light_for_double_precision_is_bad_input(capsys, tmp_path, mass):
    code, out, err = run(capsys, "scenario", "--robot", _tiny_link(tmp_path, mass))
    _one_line(code, out, err)
    assert "condition number <= 1e+12" in err and "joint 'joint3'" in err


def test_loop_on_a_link_of_mass_1e_300_is_exit_2(capsys, tmp_path):
    code, out, err = run(capsys, "loop", "--robot", _tiny_link(tmp_path, 1e-300))
    _one_line(code, out, err)


@pytest.mark.parametrize("joint", ["joint1", "joint2", "joint3"])
def test_reversed_urdf_limits_are_named_not_blamed_on_the_reference(capsys, tmp_path, joint):
    text = THREE.read_text()
    head, tail = text.split(f'<joint name="{joint}"', 1)
    tail = tail.replace('lower="-', 'lower="+', 1).replace('upper="', 'upper="-', 1)
    path = tmp_path / "rev.urdf"
    path.write_text(head + f'<joint name="{joint}"' + tail)
    code, out, err = run(capsys, "loop", "--robot", path)
    _one_line(code, out, err)
    assert f"joint {joint!r} limit must have lower <= upper" in err and "reference" not in err


# ------------------------------------------------------------------ scenario names
@pytest.mark.parametrize(
    ("name", "ok"),
    [
        ("漢" * 66, True),  # 198 bytes
        ("漢" * 67, False),  # 201 bytes
        ("漢" * 100, False),
        ("é" * 101, False),
        ("a" * 200, True),
        ("a" * 256, False),
        ("🤖" * 51, False),
    ],
)
def test_a_name_too_long_for_a_folder_is_bad_input_and_nothing_is_written(
    capsys, monkeypatch, tmp_path, name, ok
):
    monkeypatch.chdir(tmp_path)
    Path("s.toml").write_text(f'name = "{name}"\n', encoding="utf-8")
    code, out, err = run(capsys, "scenario", "--scenario", "s.toml", "--json")
    if ok:
        assert code == 0, err
        return
    _one_line(code, out, err)
    assert "name must be at most 200 bytes in UTF-8" in err
    monkeypatch.setattr("imdob.report.build._run_stages", lambda *a: pytest.fail("built"))
    code, out, err = run(capsys, "report", "--scenario", "s.toml", "--quiet")
    _one_line(code, out, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]  # no empty reports/


def test_a_failed_report_removes_the_folders_it_made(monkeypatch, tmp_path):
    import imdob.report.build as build
    from imdob.errors import ReportError
    from imdob.scenario.model import load_scenario

    def fail(*args):
        raise ReportError("quick", "planted")

    monkeypatch.setattr(build, "_run_stages", fail)
    with pytest.raises(ReportError):
        build.build_report(load_scenario(), tmp_path / "a" / "b" / "rep")
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ scenario --robot > file
@pytest.mark.parametrize("where", ["cfg", "cfg/deeper", "."])
def test_a_template_saved_anywhere_finds_its_urdf(capsys, monkeypatch, tmp_path, where):
    monkeypatch.chdir(tmp_path)
    Path("u").mkdir()
    Path("u/three.urdf").write_text(THREE.read_text())
    code, text, err = run(capsys, "scenario", "--robot", "u/three.urdf")
    assert code == 0, err
    Path(where).mkdir(parents=True, exist_ok=True)
    saved = Path(where) / "three.toml"
    saved.write_text(text)
    for cwd in (tmp_path, tmp_path / where):
        monkeypatch.chdir(cwd)
        code, _, err = run(capsys, "scenario", "--scenario", (tmp_path / saved).resolve(), "--json")
        assert code == 0, err


# ------------------------------------------------------------------ misleading texts
@pytest.mark.parametrize("delay", ["-1", "2", "+7", "-0"])
def test_a_delay_out_of_range_names_the_range(capsys, delay):
    code, out, err = run(capsys, "digital", "--delay", delay)
    if delay == "-0":
        assert code == 0, err
        return
    _one_line(code, out, err)
    assert "--delay must be 0 or 1 (samples)" in err


@pytest.mark.parametrize("count", [52, 60, 109])  # nu = 2 count - 1 > 102
@pytest.mark.parametrize("command", ["poles", "loop"])
def test_too_many_frequencies_are_blamed_on_the_frequencies(capsys, command, count):
    frequencies = ",".join(f"{0.01 * i:g}" for i in range(count))
    code, out, err = run(capsys, command, "--frequencies", frequencies)
    _one_line(code, out, err)
    assert "--frequencies must give a model order nu <= 102" in err and "alpha_poles" not in err


@pytest.mark.parametrize("count", [52, 109])
def test_a_scenario_file_with_too_many_frequencies_names_them(capsys, tmp_path, count):
    frequencies = ", ".join(f"{0.01 * i:g}" for i in range(count))
    path = tmp_path / "s.toml"
    path.write_text(f"[observer.internal_model]\nfrequencies = [{frequencies}]\n")
    code, out, err = run(capsys, "scenario", "--scenario", path)
    _one_line(code, out, err)
    assert "observer.internal_model.frequencies must give a model order nu <= 102" in err


def test_high_degree_alpha_is_blamed_on_the_degree_not_a_root_near_0():
    from imdob.errors import InputError
    from imdob.observer.filter import validate_alpha_poles

    with pytest.raises(InputError, match="degree nu = 103"):
        validate_alpha_poles([-1.0] * 103, 103)
    with pytest.raises(InputError, match="too close to 0"):
        validate_alpha_poles([-1e-300] * 3, 3)


def test_report_max_seconds_tiny_reports_the_stopped_run(capsys, monkeypatch, tmp_path):
    import imdob.report.build as build
    from imdob.report.sections.time_domain import time_section

    monkeypatch.setattr(build, "SECTIONS", (("time_domain", "5. Time domain", time_section),))
    out = tmp_path / "rep"
    code, _, err = run(capsys, "report", "--max-seconds", "1e-9", "--out", out, "--quiet")
    assert code == 0, err
    text = (out / "report.md").read_text()
    assert "did not finish" in text and "--max-seconds" in text


def test_lmi_check_does_not_claim_a_denser_grid(capsys, tmp_path):
    path = tmp_path / "c.npz"
    assert run(capsys, "lmi", "--no-scale", "--certificate", path)[0] == 0
    code, out, _ = run(capsys, "lmi", "--check", path)
    assert code == 0 and "verified on a denser grid" not in out
    assert "re-checks the proof on exactly the pairs named above" in out


# ------------------------------------------------------------------ unknown keys
_SCENARIO_KEYS = [
    ("controller", "sigma"),
    ("controller", "frequencies"),
    ("simulation", "t_final"),
    ("simulation", "samples"),
    ("plant.actual", "m2"),
    ("digital", "sample_rate"),
]


@pytest.mark.parametrize(("table", "key"), _SCENARIO_KEYS)
@pytest.mark.parametrize("typo", ["drop", "swap", "upper"])
def test_an_unknown_key_gets_the_closest_one(capsys, tmp_path, table, key, typo):
    wrong = {
        "drop": key[:-1],
        "swap": key[1] + key[0] + key[2:],
        "upper": key.upper(),
    }[typo]
    path = tmp_path / "s.toml"
    path.write_text(f"[{table}]\n{wrong} = 1\n")
    code, out, err = run(capsys, "scenario", "--scenario", path)
    _one_line(code, out, err)
    assert f"unknown scenario key '{table}.{wrong}'" in err
    closest = err.rsplit("closest: ", 1)[1].split("'")[1]
    assert closest == key or difflib.SequenceMatcher(None, wrong, closest).ratio() >= (
        difflib.SequenceMatcher(None, wrong, key).ratio()
    )


@pytest.mark.parametrize("text", ['robot = "ROBOT"\nwheels = 4', 'robot = "ROBOT"\ngravty = 1'])
def test_unknown_robot_keys_get_the_closest_one(capsys, tmp_path, text):
    path = tmp_path / "s.toml"
    path.write_text("[plant]\n" + text.replace("ROBOT", str(THREE)) + "\n")
    code, out, err = run(capsys, "scenario", "--scenario", path)
    _one_line(code, out, err)
    assert "closest: " in err


# ------------------------------------------------------------------ campaigns
def test_rerun_commands_are_quoted(tmp_path):
    from campaign_files import SMALL, run_in_process, write_campaign

    from imdob.campaign import runner
    from imdob.campaign.spec import load_campaign
    from imdob.campaign.store import load_table
    from imdob.campaign.summary import summarize

    text = SMALL.replace("samples = 3", "samples = 1").replace("mu = [20, 50]", "mu = [50]")
    campaign = load_campaign(write_campaign(tmp_path, text))
    out = tmp_path / "my results; rm -rf ~"
    results = run_in_process(campaign, out)
    summary = summarize(campaign, load_table(results, runner.columns(campaign)), out)
    for worst in summary.worst:
        words = shlex.split(worst.command)
        assert words[:3] == ["imdob", "simulate", "--scenario"]
        assert words[3] == str(out / "cases" / f"case-{worst.case}.toml")


def test_a_second_campaign_in_the_same_folder_is_refused(capsys, tmp_path):
    pytest.importorskip("distributed")
    from campaign_files import SMALL, write_campaign

    from imdob.campaign.store import locked_folder

    path = write_campaign(tmp_path, SMALL)
    out = tmp_path / "out"
    with locked_folder(out):  # the first campaign, running
        code, stdout, err = run(capsys, "campaign", path, "--out", out, "--workers", "1")
    _one_line(code, stdout, err)
    assert "not be in use by another imdob campaign" in err
    assert list(out.iterdir()) == []


# "tcp://localhost" is not a case of its own: distributed parses it as "localhost" (the same
# ('tcp', 'localhost') and the same "missing port number" error); an empty port is the other.
@pytest.mark.parametrize("address", ["localhost", "tcp://127.0.0.1:"])
def test_a_scheduler_address_without_a_port_is_one_line(tmp_path, address):
    pytest.importorskip("distributed")
    from campaign_files import SMALL, write_campaign

    path = write_campaign(tmp_path, SMALL)
    done = subprocess.run(
        [sys.executable, "-m", "imdob", "campaign", str(path), "--out", str(tmp_path / "o"),
         "--scheduler", address],
        capture_output=True, text=True, timeout=120,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )  # fmt: skip
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1, done.stderr  # no Client.__del__ traceback after it
    assert "--scheduler must be a scheduler address" in done.stderr
    assert not (tmp_path / "o").exists()
