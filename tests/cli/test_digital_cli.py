"""``imdob digital``: JSON keys, results for unstable designs, one-line errors with exit 2; the
sampled-data run of a URDF arm (``--robot``) with every simulation option."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from imdob.cli import main


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_paper_scenario_at_the_default_rate_is_an_unstable_result(capsys):
    code, out, err = run(capsys, "digital", "--json")
    assert code == 0 and err == ""
    data = json.loads(out)
    for key in (
        "sample_period_limit",
        "sigma_min",
        "method",
        "delay",
        "sample_rate",
        "stable",
        "verdict",
        "limits",
        "joint_limits",
        "notch_depths",
        "settings",
    ):
        assert key in data
    assert (data["method"], data["delay"], data["sample_rate"]) == ("zoh", 0, 1000.0)
    assert not data["stable"] and "UNSTABLE at 1000 Hz" in data["verdict"]
    assert data["sample_period_limit"] == pytest.approx(6.62e-6, rel=1e-2)
    assert data["sigma_min"] == pytest.approx(0.1516, rel=1e-3)
    assert any("continuous-time" in n for n in data["notes"])


def test_options_reach_the_analysis(capsys):
    code, out, _ = run(
        capsys,
        "digital",
        "--sample-rate",
        "20e3",
        "--sigma",
        "0.05",
        "--method",
        "tustin",
        "--delay",
        "1",
        "--velocity",
        "difference",
        "--json",
    )
    data = json.loads(out)
    assert code == 0 and data["stable"] and data["sample_period"] == pytest.approx(5e-5)
    assert (data["method"], data["delay"], data["sigma"]) == ("tustin", 1, 0.05)
    assert data["settings"]["velocity"] == "difference"


def test_alpha_poles_reach_the_analysis(capsys):
    """``--alpha-poles`` as on ``loop`` and ``poles``: the limit is that of the loop built with
    those roots (the API on the replaced scenario), and differs from the default roots'."""
    from imdob.digital.linear import DigitalLoop
    from imdob.loop.linear import LinearLoop
    from imdob.scenario.model import load_scenario

    roots = (-2.0,) * 7
    code, out, _ = run(capsys, "digital", "--alpha-poles=" + ",".join(map(str, roots)), "--json")
    data = json.loads(out)
    scenario = load_scenario().replace_observer(
        "proposed", alpha_poles=tuple(complex(r) for r in roots)
    )
    expected = DigitalLoop(LinearLoop.from_scenario(scenario), 1e-3).spectral_radius
    default = DigitalLoop(LinearLoop.from_scenario(load_scenario()), 1e-3).spectral_radius
    assert code == 0 and data["spectral_radius"]["proposed"] == pytest.approx(expected, rel=1e-12)
    assert abs(expected - default) > 1e-6 * default


def test_single_joint_and_a_simulation(capsys):
    argv = ["digital", "--m-bar", "1", "--m", "1", "--sigma", "0.01", "--json"]
    code, out, _ = run(capsys, *argv)
    data = json.loads(out)
    assert code == 0 and data["joint_limits"] == []
    assert data["sample_period_limit"] * 50 / 0.01 == pytest.approx(1.3831, rel=1e-4)
    argv = ["digital", "--sigma", "0.3", "--simulate", "proposed", "--t-final", "1"]
    code, out, _ = run(capsys, *argv)
    assert code == 0 and "sampled-data run (proposed, 1001 samples): finished" in out
    argv = ["digital", "--simulate", "chen", "--t-final", "1", "--curves", "--json"]
    code, out, _ = run(capsys, *argv)
    data = json.loads(out)
    assert code == 0 and data["simulation"]["outcome"] == "diverged"  # c = 1000 at 1 kHz
    assert data["simulation"]["status"] == -2  # the status codes of every run
    assert data["curves"]["sigmas"] and data["curves"]["chen_limit"] < 1e-3


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--sample-rate", "0"], "--sample-rate must be finite and > 0 (Hz), got 0.0"),
        (["--sample-rate", "-1"], "--sample-rate must be finite and > 0 (Hz), got -1.0"),
        (["--sample-rate", "1e999"], "--sample-rate must"),
        (["--sample-rate", "inf"], "--sample-rate must"),
        (["--sample-period", "20"], "--sample-period must be at most the horizon"),
        (["--sample-rate", "1e3", "--sample-period", "1e-3"], "not allowed with argument"),
        (["--encoder-resolution", "-1e-3"], "--encoder-resolution must be finite and >= 0"),
        (["--angle-noise", "-1"], "--angle-noise must be finite and >= 0, got -1.0"),
        (["--torque-limits", "40,15,3"], "--torque-limits must have one limit per joint (2)"),
        (["--method", "foh"], "--method must be one of 'zoh', 'tustin', 'euler', got 'foh'"),
        (["--delay", "2"], "--delay must be 0 or 1 (samples), got 2"),
        (["--delay", "one"], "--delay must be an integer in decimal digits"),
        (["--simulate", "pid"], "--simulate must be one of 'proposed', 'chen', "),
        (["--t-final", "1"], "--t-final must be given only together with --simulate"),
        (["--m", "2"], "--m must be given only together with --m-bar"),
        (["--sigma", "1.5"], "--sigma must be in (0, 1)"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    code, out, err = run(capsys, "digital", *argv)
    assert code == 2 and out == ""
    assert message in err and err.count("\n") == 1


THREE_LINK = str(Path(__file__).parents[1] / "data" / "three_link_planar.urdf")


def test_robot_simulation_takes_every_simulation_option(capsys):
    pytest.importorskip("pinocchio")
    argv = [
        "digital",
        "--robot",
        THREE_LINK,
        "--sample-rate",
        "10e3",
        "--sigma",
        "0.6",
        "--simulate",
        "chen",
        "--chen-c",
        "100",
        "--t-final",
        "0.05",
        "--delay",
        "1",
        "--method",
        "tustin",
        "--torque-limits",
        "60,40,3",
        "--encoder-resolution",
        "1e-5",
        "--velocity",
        "difference",
        "--velocity-cutoff",
        "500",
        "--angle-noise",
        "1e-6",
        "--frequency-mismatch",
        "0.01",
        "--json",
    ]
    code, out, err = run(capsys, *argv)
    assert code == 0 and err == ""
    sim = json.loads(out)["simulation"]
    assert (sim["outcome"], sim["samples"], sim["path"], sim["chen_c"]) == (
        "finished",
        501,
        "generic",
        100.0,
    )
    assert len(sim["metrics"]["peak_torque"]) == 3
    assert sim["metrics"]["peak_torque"][2] == pytest.approx(3.0)
    code, out, _ = run(capsys, "digital", "--robot", THREE_LINK, "--simulate", "proposed")
    assert (
        code == 0
        and "sampled-data run (proposed, 3 samples): diverged at t = 0.002 s: |tau1|" in out
    )


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--torque-limits", "40,15"], "--torque-limits must have one limit per joint (3)"),
        (["--frequency-mismatch", "0.1,0.2"], "--frequency-mismatch must"),
        (["--chen-c", "0"], "--chen-c must be > 0, got 0.0"),
    ],
)
def test_robot_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    pytest.importorskip("pinocchio")
    code, out, err = run(capsys, "digital", "--robot", THREE_LINK, "--simulate", "ct", *argv)
    assert code == 2 and out == ""
    assert message in err and err.count("\n") == 1
