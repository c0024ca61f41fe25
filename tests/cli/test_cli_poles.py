"""``imdob poles``: JSON and text output, any frequency set, and one-line errors (exit 2)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from imdob.cli import main

DESIGN_KEYS = {
    "nu",
    "delta",
    "alpha",
    "one_minus_Q",
    "poles",
    "expected_poles",
    "verified",
    "max_abs_one_minus_Q_at_frequencies",
    "seconds",
}


def _json(capsys, *args: str) -> dict:
    assert main(["poles", *args, "--json"]) == 0
    out, err = capsys.readouterr()
    assert err == "" and out.count("\n") == 1  # one JSON object, nothing else
    return json.loads(out)


def _poles(data: dict, key: str = "poles") -> set[tuple[float, float, int]]:
    return {(p["re"], p["im"], p["multiplicity"]) for p in data[key]}


def test_json_certificate_for_the_paper(capsys) -> None:
    data = _json(capsys)
    assert set(data) >= DESIGN_KEYS
    assert data["nu"] == 7 and data["verified"] is True
    assert data["alpha"] == [1, 7, 21, 35, 35, 21, 7]
    assert data["delta"] == [0, 900, 0, 361, 0, 38, 0]
    expected = {(0.0, 0.0, 1)} | {(0.0, s * w, 1) for w in (2.0, 3.0, 5.0) for s in (1, -1)}
    assert _poles(data) == expected == _poles(data, "expected_poles")
    assert data["one_minus_Q"] == "s*(s**2 + 4)*(s**2 + 9)*(s**2 + 25)/(s + 1000)**7"
    assert 0 <= data["max_abs_one_minus_Q_at_frequencies"] < 1e-15
    assert data["seconds"] > 0


@pytest.mark.parametrize(
    ("args", "imaginary_parts"),
    [
        (["--frequencies", "1.5,7"], {1.5, -1.5, 7.0, -7.0}),
        (["--frequencies", "0"], {0.0}),
        (["--frequencies", "0,1,2,3,4,5,6,7"], {0.0} | {float(k) for k in range(-7, 8)}),
        (["--frequencies", "0.25, 1/3,2.5"], {s * w for w in (0.25, 1 / 3, 2.5) for s in (1, -1)}),
        (["--frequencies", "pi/5"], {0.6283185307179586, -0.6283185307179586}),
        (["--frequencies", "0,2", "--alpha-poles", "-1,-2+1j,-2-1j"], {0.0, 2.0, -2.0}),
        (["--frequencies", "3", "--alpha", "1,2", "--sigma", "0.25"], {3.0, -3.0}),
        (["--sigma", "1e-4"], {0.0, 2.0, -2.0, 3.0, -3.0, 5.0, -5.0}),
    ],
)
def test_any_frequency_set_verifies(capsys, args, imaginary_parts) -> None:
    data = _json(capsys, *args)
    assert data["verified"] is True
    assert {p["im"] for p in data["poles"]} == imaginary_parts
    assert all(p["re"] == 0 and p["multiplicity"] == 1 for p in data["poles"])
    assert data["nu"] == len(imaginary_parts)


def test_decimal_text_is_exact(capsys) -> None:
    data = _json(capsys, "--frequencies", "1.5,7", "--sigma", "0.001")
    assert data["exact"]["frequencies"] == ["3/2", "7"] and data["exact"]["sigma"] == "1/1000"
    assert {p["exact"] for p in data["poles"]} == {"3*I/2", "-3*I/2", "7*I", "-7*I"}


@pytest.mark.parametrize("extra", [[], ["--symbolic-frequencies"]])
def test_symbolic(capsys, extra) -> None:
    data = _json(capsys, "--symbolic", *extra)
    assert data["verified"] is True and data["alpha"][0] == "alpha_1" and data["sigma"] == "sigma"
    assert data["max_abs_one_minus_Q_at_frequencies"] is None
    assert data["conditions"] and data["assumptions"]
    if extra:
        assert {p["exact"] for p in data["poles"]} >= {"I*w_1", "-I*w_3"}


def test_human_text(capsys) -> None:
    assert main(["poles", "--frequencies", "0,2"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    assert "1 - Q(s)   = s*(s**2 + 4)/(s + 1000)**3" in out
    assert "\n  2j  " in out and "\n  -2j  " in out and "*I" not in out  # poles as 2j, not 2*I
    assert out.rstrip().splitlines()[-1].startswith("verified: yes")


def test_scenario_supplies_defaults(tmp_path, capsys) -> None:
    scenario = tmp_path / "s.toml"
    scenario.write_text(
        "[observer.internal_model]\nsigma = 0.01\nfrequencies = [1.5, 7]\n", encoding="utf-8"
    )
    data = _json(capsys, "--scenario", str(scenario))
    assert data["exact"]["sigma"] == "1/100" and data["exact"]["frequencies"] == ["3/2", "7"]
    assert data["verified"] is True
    overridden = _json(capsys, "--scenario", str(scenario), "--sigma", "0.2")
    assert overridden["exact"]["sigma"] == "1/5"


BAD = [
    (["--frequencies", "-1"], "frequencies must be >= 0 (0 for a constant), got -1.0"),
    (["--frequencies", "2,-1"], "frequencies must be >= 0 (0 for a constant), got -1.0"),
    (["--frequencies", "nan"], "frequencies must be a number or an arithmetic expression"),
    (["--frequencies", "2,3,2"], "frequencies must not repeat a frequency, got 2.0"),
    (["--frequencies", ""], "frequencies must be a non-empty set, got []"),
    (["--frequencies", "1,,2"], "frequencies must be a comma-separated list of numbers"),
    (["--frequencies", "2,x"], "frequencies must be a number or an arithmetic expression"),
    (["--frequencies", "1e999"], "frequencies must be representable as a double"),
    (["--alpha-poles", "-1,-1,-1,2,-1,-1,-1"], "alpha_poles must lie in the open left half-plane"),
    (["--alpha-poles", "-1,-1,-1,0,-1,-1,-1"], "got root 0.0"),
    (["--frequencies", "2", "--alpha-poles", "0.5+1j,0.5-1j"], "got root 0.5+1j"),
    (["--alpha-poles", "-1,-1"], "alpha_poles must have nu = 7 entries"),
    (["--alpha", "1,2,1"], "alpha must have nu = 7 entries, got [1.0, 2.0, 1.0]"),
    (["--frequencies", "0,2", "--alpha", "1,1,1"], "alpha must make p_alpha Hurwitz"),
    (["--frequencies", "2", "--alpha-poles", "-1+1j,-2"], "got -1+1j without -1-1j"),
    (["--frequencies", "2", "--alpha-poles", "-1+1j,-1-2j"], "its conjugate"),
    (["--alpha-poles", "-1,a,-1,-1,-1,-1,-1"], "alpha_poles must be a number"),
    (["--sigma", "0"], "sigma must be in (0, 1), got 0.0"),
    (["--sigma", "1"], "sigma must be in (0, 1), got 1.0"),
    (["--sigma", "-0.1"], "sigma must be in (0, 1), got -0.1"),
    (["--sigma", "2.5"], "sigma must be in (0, 1), got 2.5"),
    (["--sigma", "0.1x"], "sigma must be a number or an arithmetic expression"),
    (["--alpha", "1,2,z,4,5,6,7"], "alpha must be a number or an arithmetic expression"),
    (["--symbolic", "--sigma", "0.1"], "--sigma must not be given with --symbolic"),
    (["--alpha", "1", "--alpha-poles", "-1"], "not allowed with argument --alpha"),
]


def test_subprocess_entry_point() -> None:
    bad = subprocess.run(
        [sys.executable, "-m", "imdob", "poles", "--frequencies", "2,2"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr == "imdob: error: frequencies must not repeat a frequency, got 2.0\n"
    good = subprocess.run(
        [sys.executable, "-m", "imdob", "poles", "--alpha-poles", "-1,-1,-1,-1,-1,-1,-1", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert good.returncode == 0 and good.stderr == ""
    assert json.loads(good.stdout)["verified"] is True


NEW_BAD = [
    (["--frequencies", "٣"], "frequencies must be a number or an arithmetic expression"),
    (["--sigma", "０.５"], "sigma must be a number or an arithmetic expression"),
    (["--alpha-poles", "-٣,-1,-1,-1,-1,-1,-1"], "alpha_poles must be a number or an arithmetic"),
    (["--frequencies", "1e200"], "frequencies must keep prod (1 + w^2) below 1.8e308"),
    (["--frequencies", "0,1e-200"], "frequencies must be 0 or >= 1.49e-154"),
    (["--frequencies", "pi/0"], "frequencies must not divide by zero, got 'pi/0'"),
    (["--sigma", "((9**64)**64)**64"], "sigma must be finite, got '((9**64)**64)**64'"),
    # the rule the other commands apply (issue 14: poles printed an underflowed 1 - Q here)
    (["--sigma", "1e-300"], "sigma must be >= 1.1e-44 for nu = 7 (sigma^nu must not underflow)"),
    (
        ["--alpha-poles", "-1e308,-1,-1,-1,-1,-1,-1"],
        "alpha_poles must give p_alpha finite coefficients (a root is too large), got -1e+308",
    ),
]


@pytest.mark.parametrize(
    ("args", "message"), BAD + NEW_BAD, ids=[" ".join(a) for a, _ in BAD + NEW_BAD]
)
def test_bad_input_is_one_line_exit_2(capsys, args, message) -> None:
    """Including other scripts' digits (not numbers) and values a double cannot carry."""
    assert main(["poles", *args, "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("imdob: error: ")
    assert message in err, err
    assert "Traceback" not in err and "np.float64" not in err


def test_unknown_top_level_option_is_named(capsys) -> None:
    assert main(["--frobnicate"]) == 2
    assert capsys.readouterr().err == (
        "imdob: error: unrecognized arguments: --frobnicate (see `imdob --help`)\n"
    )
