"""``[design]`` requirements: defaults, one-line errors, the exit codes of ``imdob design``."""

from __future__ import annotations

import pytest

from imdob.cli import main
from imdob.errors import InputError
from imdob.scenario.design import design_from_mapping

NAMES = ("proposed", "chen", "dob", "eso")


def test_defaults_are_a_real_controller() -> None:
    r = design_from_mapping({}, NAMES)
    assert (r.digital.sample_rate, r.digital.delay, r.digital.method) == (1000.0, 1, "tustin")
    assert r.radius_margin == 0.5 and r.mismatch_band == 0.02 and r.observers == ()


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"radius_margin": 0}, "design.radius_margin must be in (0, 1], got 0"),
        ({"configurations": 0}, "design.configurations must be in 1..64, got 0"),
        ({"mismatch_band": 0.9}, "design.mismatch_band must be in [0, 0.5] (a band +-m), got 0.9"),
        ({"time_budget": -1}, "design.time_budget must be in (0, 3600] s, got -1"),
        ({"observers": ["luenberger"]}, "design.observers must name registered observers"),
        ({"observers": ["chen", "chen"]}, "design.observers must name each observer once"),
        ({"sample_rate": 0}, "design.sample_rate must be finite and > 0 (Hz), got 0"),
        ({"delay": 2}, "design.delay must be 0 or 1 (samples), got 2"),
        ({"finalist": 2}, "unknown scenario key 'design.finalist'"),
    ],
)
def test_bad_requirements_are_one_line(table, message) -> None:
    with pytest.raises(InputError) as info:
        design_from_mapping(table, NAMES)
    text = str(info.value)
    assert text.startswith(message) and "\n" not in text


def _exit(argv, capsys) -> tuple[int, str]:
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    return code, err[-1] if err else ""


def test_torque_limits_of_the_wrong_length_exit_2(tmp_path, capsys) -> None:
    path = tmp_path / "limits.toml"
    path.write_text("[design]\ntorque_limits = [50, 20, 10]\n")
    code, line = _exit(["design", "--scenario", str(path), "--out", str(tmp_path / "o")], capsys)
    assert code == 2
    assert line == (
        "imdob: error: design.torque_limits must have one limit per joint (2), got [50.0, 20.0, "
        "10.0]"
    )
    assert not (tmp_path / "o").exists()  # nothing written


def test_a_rate_no_design_can_meet_exits_2(tmp_path, capsys) -> None:
    """At 4 Hz with one sample of delay computed torque alone, the outer loop every design
    keeps, is unstable: bad requirements, not an infeasible design."""
    code, line = _exit(["design", "--sample-rate", "4", "--out", str(tmp_path / "o")], capsys)
    assert code == 2
    assert line.startswith("imdob: error: --sample-rate must let computed torque alone")
    assert not (tmp_path / "o").exists()


def test_options_are_named_as_options(tmp_path, capsys) -> None:
    code, line = _exit(["design", "--delay", "3", "--out", str(tmp_path / "o")], capsys)
    assert (code, line) == (2, "imdob: error: --delay must be an integer, got '3'") or (
        code == 2 and line.startswith("imdob: error: --delay must be 0 or 1")
    )


def test_the_written_scenario_keeps_what_the_design_did_not_choose(tmp_path) -> None:
    """A user's file with the old ``[controller]`` spelling: the observers the design does not
    tune keep the file's values in designed.toml (they were dropped: Chen's c reverted to its
    default), the chosen one gets the design's."""
    import argparse
    import warnings
    from types import SimpleNamespace

    from imdob.cli.design import designed_toml
    from imdob.observer import ClassicalDOB
    from imdob.scenario.design import design_from_mapping
    from imdob.scenario.model import load_scenario

    user = tmp_path / "mine.toml"
    user.write_text("[controller]\nchen_c = 300.0\nsigma = 0.01\n", encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)  # the deprecation notes of the load
        scenario = load_scenario(user)
    chosen = ClassicalDOB(omega_q=123.0, order=2)
    result = SimpleNamespace(
        requirements=design_from_mapping({"observers": ["dob"]}, ("proposed", "chen", "dob")),
        chosen_observers=lambda: (chosen,),
    )
    args = argparse.Namespace(scenario=str(user), command_line="imdob design")
    written = tmp_path / "designed.toml"
    written.write_text(designed_toml(scenario, result, args), encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("error", FutureWarning)  # written in the new spelling
        designed = load_scenario(written)
    assert designed.observer("chen").c == 300.0
    assert designed.observer("proposed").sigma == 0.01
    assert designed.observer("dob") == chosen
