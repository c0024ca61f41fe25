"""``imdob loop``: the contract of the README (keys, --json, one-line errors with exit 2)."""

from __future__ import annotations

import json

import pytest

from imdob.cli import main


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_json_keys(capsys):
    code, out, err = run(capsys, "loop", "--json")
    assert code == 0 and err == ""
    data = json.loads(out)
    for key in (
        "gain_margin",
        "phase_margin",
        "notch_depths",
        "inertia_ratio_limit",
        "inertia_ratio_agreement",
        "inertia_ratio",
        "predicted_steady_state_error",
        "margins",
    ):
        assert key in data
    assert data["inertia_ratio_agreement"] < 1e-6
    for joint in data["inertia_ratio"]:
        assert (
            abs(joint["limit_nyquist"] - joint["limit_eig_A_psi"])
            <= 1e-6 * joint["limit_eig_A_psi"]
        )
    depths = {(d["observer"], d["frequency"]): d for d in data["notch_depths"]}
    assert depths[("proposed", 2.0)]["exact_zero"] and not depths[("chen", 2.0)]["exact_zero"]


def test_text_output_and_files(capsys, tmp_path):
    argv = ["--configuration", "0.17,0.61", "--omega", "0.1,1,10,100,1e3,1e4", "--time-domain"]
    code, out, _ = run(capsys, "loop", *argv, "--out", str(tmp_path))
    assert code == 0
    assert "q* = (0.17, 0.61)" in out and "inertia ratio" in out and "exact 0" in out
    saved = json.loads((tmp_path / "loop.json").read_text())
    assert saved["configuration"] == [0.17, 0.61] and saved["frequency_grid"]["points"] == 6
    assert saved["linear_time_response"]["chen"]["ss_max_error"][0] > 1e-4
    for stem in ("loop_nyquist", "loop_bode_error", "loop_time_error"):
        assert (tmp_path / "figures" / f"{stem}.png").stat().st_size > 0


def test_siso_with_m_bar(capsys):
    code, out, _ = run(capsys, "loop", "--m-bar", "2", "--m", "2.5", "--json")
    data = json.loads(out)
    assert code == 0 and data["mode"] == "siso"
    assert data["M"] == [[2.5]] and data["M_bar"] == [[2.0]]
    assert data["inertia_ratio"][0]["ratio"] == pytest.approx(1.25)
    code, out, _ = run(capsys, "loop", "--m-bar", "2", "--sigma", "0.01", "--json")
    assert code == 0 and json.loads(out)["sigma"] == 0.01


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--configuration", "0.1"], "--configuration must have length 2"),
        (["--configuration", "0.1,0.2,0.3"], "--configuration must have length 2"),
        (["--configuration", "a,b"], "--configuration must be a number"),
        (["--omega", ""], "--omega must be a comma-separated list"),
        (["--omega", "3,2,1"], "--omega must be strictly increasing"),
        (["--omega", "0,1,2"], "--omega must contain only frequencies > 0"),
        (["--m-bar", "-1"], "--m-bar must be > 0"),
        (["--m-bar", "1", "--m", "0"], "--m must be > 0"),
        (["--m", "2"], "--m must be given only together with --m-bar"),
        (["--m-bar", "1", "--joint", "3"], "--joint must be <= 2, got 3"),
        (["--sigma", "1.5"], "--sigma must be in (0, 1)"),
        (["--alpha-poles=-1,-1"], "alpha_poles must have nu = 7 entries"),
        (["--alpha-poles=1,-1,-1,-1,-1,-1,-1"], "alpha_poles must lie in the open left"),
        (["--frequencies", "0,-2"], "frequencies must be >= 0"),
        (["--frequencies", "0,1e-400"], "--frequencies must be representable as a double"),
        (
            ["--omega", "1e-300,1e300"],
            "--omega must lie in [1.4e-43, 7.2e+42] rad/s (omega^nu representable in double "
            "precision, nu = 7), got 1e-300",
        ),
        (["--omega", "1,1e60"], "--omega must lie in [1.4e-43, 7.2e+42] rad/s"),
        (["--scenario", "/nonexistent.toml"], "--scenario must be an existing file"),
    ],
)
def test_bad_input_is_one_line_exit_2(capsys, argv, message):
    code, out, err = run(capsys, "loop", *argv, "--json")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and message in err


def test_joint_without_m_bar_is_refused(capsys):
    code, out, err = run(capsys, "loop", "--joint", "2", "--json")
    assert code == 2 and out == ""
    assert err == "imdob: error: --joint must be given only together with --m-bar, got '2'\n"


def test_a_breakdown_inside_the_analysis_is_one_line_exit_1(capsys, monkeypatch):
    """Any failure below the CLI (here a made-up one) is one line with exit 1, no traceback."""
    import imdob.loop.analysis

    def broken(*args, **kwargs):
        raise ValueError("cannot convert\nfloat NaN to integer")

    monkeypatch.setattr(imdob.loop.analysis, "loop_analysis", broken)
    code, out, err = run(capsys, "loop", "--json")
    assert code == 1 and out == ""
    assert err == (
        "imdob: error: imdob loop failed: ValueError: cannot convert float NaN to integer\n"
    )
    monkeypatch.setenv("IMDOB_DEBUG", "1")  # for whoever chases the bug: the traceback
    with pytest.raises(ValueError, match="cannot convert"):
        run(capsys, "loop", "--json")


def test_numpy_warnings_stay_off_stderr(capsys, monkeypatch):
    import warnings

    import imdob.loop.analysis

    analysis = imdob.loop.analysis.loop_analysis

    def noisy(*args, **kwargs):
        warnings.warn("overflow encountered in multiply", RuntimeWarning, stacklevel=1)
        return analysis(*args, **kwargs)

    monkeypatch.setattr(imdob.loop.analysis, "loop_analysis", noisy)
    code, out, err = run(capsys, "loop", "--json")
    assert code == 0 and err == "" and json.loads(out)["scenario"] == "paper"


def test_fifteen_frequencies_give_a_verdict_not_a_crash(capsys):
    """Main exited 1 ("cannot convert float NaN to integer", python-control's Nyquist at
    nu = 29). The closed loop is unstable (checked against an independent state matrix in
    test_loop_verdicts); Nyquist agrees on every row."""
    freqs = ",".join(str(k) for k in range(15))
    code, out, err = run(capsys, "loop", "--frequencies", freqs, "--json")
    assert code == 0 and err == ""
    data = json.loads(out)
    assert data["verdict"]["proposed"]["stable"] is False
    assert data["verdict"]["proposed"]["nyquist_agrees"] is True
    assert data["verdict"]["chen"]["stable"] is True
    assert all(m["nyquist_agrees"] for rows in data["margins"].values() for m in rows)


def test_a_design_that_does_not_work_is_a_result(capsys):
    """A Hurwitz alpha with a slow pair is valid input: main exited 2 as if it were not."""
    poles = "--alpha-poles=-0.01+5j,-0.01-5j,-1,-1,-1,-1,-1"
    code, out, err = run(capsys, "loop", poles)
    assert code == 0 and err == ""
    verdict = next(line for line in out.splitlines() if line.startswith("  proposed (internal"))
    assert "UNSTABLE" in verdict
    assert "none: not even the nominal arm (s = 0) is stable" in out
    assert "note: closed loop with the proposed observer is UNSTABLE" in out


def test_tiny_sigma_keeps_the_nyquist_check(capsys):
    """Once declined ("not representable") at sigma = 1e-40; issue 23: 1 - Q_chi as a product of
    ratios stays representable down to the smallest sigma accepted."""
    code, out, err = run(capsys, "loop", "--sigma", "1e-40", "--json")
    assert code == 0 and err == ""
    data = json.loads(out)
    assert data["verdict"]["proposed"]["stable"] is True
    assert data["verdict"]["proposed"]["nyquist_agrees"] is True
    assert not any("not representable in double precision" in n for n in data["notes"])
    assert data["gain_margin"] == pytest.approx(0.5523, rel=1e-3)
    assert data["verdict"]["chen"]["nyquist_agrees"] is True  # Chen's loop has no sigma
