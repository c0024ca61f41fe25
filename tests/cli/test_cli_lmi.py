"""``imdob lmi``: JSON contract, certificate file, text output and bad input (exit 2)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import imdob.cli.lmi
from imdob.cli import main

FAST = ["--no-scale", "--samples", "12"]
KEYS = ("set", "n_samples", "hurwitz", "max_real_eig", "feasible", "worst_lmi_eig", "P_cond",
        "seconds", "margin", "max_real_eig_at", "status", "verified", "dense_samples")  # fmt: skip


def run_json(capsys, *args: str) -> dict:
    assert main(["lmi", "--json", *args]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    return json.loads(out)


def test_configuration_json_keys(capsys):
    d = run_json(capsys, *FAST)
    for key in KEYS:
        assert key in d
    assert d["set"] == "configuration" and d["n_samples"] == 12 and d["dense_samples"] == 45
    assert d["hurwitz"] is True and d["max_real_eig"] < 0 and d["max_real_eig_at"]["q2"] is not None
    assert d["feasible"] is True and d["verified"] is True and d["margin"] <= 0
    assert d["worst_lmi_eig"] == pytest.approx(-1.0, rel=1e-6) and d["P_cond"] > 1
    assert "admissible_scale" not in d


@pytest.mark.slow
def test_default_run_answers_the_questions(capsys):
    """The paper scenario: Hurwitz and a certificate on the configuration set; the scale."""
    d = run_json(capsys)
    assert d["n_samples"] == 72 and d["hurwitz"] and d["feasible"] and d["verified"]
    assert d["admissible_scale"] == pytest.approx(7.1875)
    assert d["hurwitz_scale"] == pytest.approx(8.6875)
    assert d["scale"]["inadmissible"] == pytest.approx(7.25)


def test_box_is_not_hurwitz(capsys):
    d = run_json(capsys, "--set", "box", "--samples", "4")
    assert d["n_samples"] == 4 * 6 and d["hurwitz"] is False and d["max_real_eig"] > 0
    assert d["feasible"] is False and d["status"] == "infeasible" and d["P_cond"] is None
    assert d["admissible_scale"] is None  # not even the nominal arm's box
    assert "m- I <= M <= m+ I" in d["description"]


def test_ratio_set_options(capsys):
    d = run_json(capsys, "--set", "ratio", "--ratio", "0.9,1.1", "--m-bar", "2", *FAST)
    assert d["set"] == "ratio" and d["n"] == 1 and d["feasible"]
    assert "m_bar = 2" in d["description"] and "[0.9, 1.1]" in d["description"]


def test_alpha_and_mu_options(capsys):
    d = run_json(capsys, "--alpha-poles", "-2,-2,-2,-2,-2,-2,-2", "--mu", "100", *FAST)
    assert d["mu"] == 100.0 and d["alpha"][0] == pytest.approx(2.0**7)


def test_certificate_file_checks_with_numpy_alone(capsys, tmp_path):
    target = tmp_path / "cert.npz"
    d = run_json(capsys, "--certificate", str(target), *FAST)
    assert d["certificate"] == str(target)
    assert [p.name for p in tmp_path.iterdir()] == ["cert.npz"]
    code = (  # a fresh interpreter that imports numpy only
        "import numpy as np, sys\n"
        "d = np.load(sys.argv[1])\n"
        "P, M, Mb, a = d['P'], d['M'], d['M_bar'], d['alpha']\n"
        "mu, nu, n, worst = float(d['mu']), int(d['nu']), d['M'].shape[-1], -np.inf\n"
        "for Mk, Mbk in zip(M, Mb):\n"
        "    Mi, I = np.linalg.inv(Mk), np.eye(n)\n"
        "    A = np.block([[np.kron(I, np.eye(nu, k=1)), mu * np.kron(I, a[::-1][:, None])],\n"
        "                  [-np.kron(Mi, np.eye(1, nu)), -mu * (Mi + np.linalg.inv(Mbk))]])\n"
        "    worst = max(worst, np.linalg.eigvalsh(P @ A + A.T @ P + np.eye(len(P))).max())\n"
        "assert 'imdob' not in sys.modules\n"
        "print(np.linalg.eigvalsh(P).min() > 0 and worst <= 0, worst)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code, str(target)], capture_output=True, text=True, check=True
    )
    ok, worst = done.stdout.split()
    assert ok == "True" and float(worst) == pytest.approx(d["worst_lmi_eig"], rel=1e-6)
    with np.load(target) as data:
        assert str(data["set"]) == "configuration" and data["M"].shape == (12, 2, 2)


def test_text_output(capsys):
    assert main(["lmi", *FAST]) == 0
    out = capsys.readouterr().out
    assert "A_psi Hurwitz" in out and "common P_psi" in out and "(15) holds" in out


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--samples", "1"], ["--samples", ">= 2", "1"]),
        (["--samples", "many"], ["--samples", "integer", "'many'"]),
        (["--dense", "0"], ["--dense", ">= 2", "0"]),
        (["--set", "cube"], ["--set must be one of", "'configuration', 'box', 'ratio'", "'cube'"]),
        (["--mu", "-1"], ["--mu", "> 0", "-1.0"]),
        (["--mu", "0"], ["--mu", "> 0", "0.0"]),
        (["--alpha-poles", "1,-1,-1,-1,-1,-1,-1"], ["alpha_poles", "left half-plane", "1"]),
        (["--alpha", "1,1,1,1,1,1,1"], ["alpha", "Hurwitz", "root"]),
        (["--alpha-poles", "-1,-1"], ["alpha_poles", "nu = 7"]),
        (["--set", "ratio", "--m-bar", "-1"], ["m_bar", "> 0", "-1.0"]),
        (["--set", "ratio", "--ratio", "-1,2"], ["ratio", "> 0", "-1.0"]),
        (["--set", "ratio", "--ratio", "2,1"], ["ratio", "LO <= HI"]),
        (["--ratio", "0.9,1.1"], ["--ratio", "--set ratio", "'configuration'"]),
        (["--certificate", "/nonexistent/dir/c.npz"], ["certificate", "existing directory"]),
        (["--certificate", ""], ["--certificate", "be a file name, not a directory", "''"]),
        (["--certificate", "."], ["--certificate", "be a file name, not a directory", "'.'"]),
        (["--samples", "٣"], ["--samples", "integer", "'٣'"]),
        (["--set", "box", "--samples", "80"], ["--samples", "<= 79", "100000 inertia", "80"]),
        (["--set", "box", "--dense", "316"], ["--dense", "<= 315", "100000 inertia", "316"]),
        (["--samples", "25001"], ["--samples", "<= 25000", "25001"]),
        (["--time-limit", "0"], ["--time-limit", "> 0", "0.0"]),
        (["--time-limit", "soon"], ["--time-limit", "'soon'"]),
        (["--check", "x.npz", "--certificate", "y.npz"], ["--certificate", "not allowed"]),
        (
            ["--alpha-poles", "-1e308,-1,-1,-1,-1,-1,-1"],
            ["alpha_poles must give p_alpha finite coefficients", "-1e+308"],
        ),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, args, words):
    assert main(["lmi", "--no-scale", *args]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith("imdob: error: ")
    for word in words:
        assert word in err


def test_bad_input_from_a_real_process():
    done = subprocess.run(
        [sys.executable, "-m", "imdob", "lmi", "--samples", "1", "--json"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.strip() == "imdob: error: --samples must be >= 2, got 1"


def test_beyond_the_admissible_scale_is_reported_as_not_found(capsys):
    d = run_json(capsys, "--set-scale", "8", "--samples", "24", "--no-scale")
    assert d["hurwitz"] is True and d["feasible"] is False and d["status"] == "inconclusive"
    assert d["scale_of_set"] == 8.0 and d["P_cond"] is None and d["verified"] is False
    low, high = d["search"]["trace_margin_lower"], d["search"]["trace_margin_upper"]
    assert low <= 0 <= high and "no certificate" in d["message"]


def test_non_finite_result_writes_no_certificate(capsys, monkeypatch, tmp_path):
    from imdob.robust.analysis import RobustResult

    to_dict = RobustResult.to_dict
    monkeypatch.setattr(RobustResult, "to_dict", lambda self: {**to_dict(self), "rho": np.nan})
    assert main(["lmi", *FAST, "--certificate", str(tmp_path / "c.npz")]) == 1
    assert capsys.readouterr().err == (
        "imdob: error: imdob lmi failed: ValueError: non-finite number nan in JSON output\n"
    )
    assert list(tmp_path.iterdir()) == []


def _write(tmp_path, name: str, arrays: dict) -> str:
    path = tmp_path / name
    np.savez(path, **arrays)
    return str(path)


def test_check_holds_and_rejects_tampered_wrong_shape_and_other_set(capsys, tmp_path):
    """--check re-derives A_psi from the file (numpy only): a good file holds (exit 0), also
    for a denser grid of the same set; a tampered P, a P of the wrong size or pairs of another
    set: 'does not hold' with the worst sample, one line, exit 1."""
    good = str(tmp_path / "good.npz")
    run_json(capsys, "--certificate", good, *FAST)
    d = run_json(capsys, "--check", good)
    assert d["holds"] and d["proof"] == "certificate" and d["same_pairs_as_file"]
    assert d["n_samples"] == 12 and "sigma small enough" in d["statement"]
    d = run_json(capsys, "--check", good, "--samples", "40")  # P found on 12 holds on 40
    assert d["holds"] and not d["same_pairs_as_file"] and d["n_samples"] == 40
    with np.load(good) as data:
        arrays = {key: data[key] for key in data.files}
    cases = {
        "weak": ({**arrays, "P": arrays["P"] / 4}, ["fails at sample", "worst sample"]),
        "shape": ({**arrays, "P": arrays["P"][:8, :8]}, ["shape (8, 8)", "(16, 16)"]),
    }
    for name, (changed, words) in cases.items():
        assert main(["lmi", "--check", _write(tmp_path, f"{name}.npz", changed)]) == 1
        out, err = capsys.readouterr()
        assert out == "" and err.count("\n") == 1 and "does not hold" in err, name
        for word in words:
            assert word in err, (name, word)
    for other in (["--set", "box", "--samples", "3"], ["--mu", "200"]):  # other pairs, design
        assert main(["lmi", "--check", good, *other]) == 1
        err = capsys.readouterr().err
        assert "does not hold for the requested" in err and "worst sample" in err, other


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (None, ["is not a certificate file"]),
        ({"M": None}, ["no array 'M'"]),
        ({"P": np.full((16, 16), np.nan)}, ["'P'", "non-finite"]),
        ({"M": "text"}, ["'M'", "numbers"]),
        ({"M_bar": -np.eye(2)[None].repeat(12, 0)}, ["'M_bar'", "positive definite"]),
    ],
)
def test_check_malformed_file_is_one_line_exit_2(capsys, tmp_path, change, words):
    good = str(tmp_path / "good.npz")
    run_json(capsys, "--certificate", good, *FAST)
    if change is None:
        path = tmp_path / "bad.npz"
        path.write_text("not an archive")
    else:
        with np.load(good) as data:
            arrays = {key: data[key] for key in data.files}
        for key, value in change.items():
            if value is None:
                del arrays[key]
            else:
                arrays[key] = np.array(value)
        path = tmp_path / "bad.npz"
        np.savez(path, **arrays)
    assert main(["lmi", "--check", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith("imdob: error: --check: ")
    for word in words:
        assert word in err


def test_help_states_the_default_budget(capsys):
    with pytest.raises(SystemExit):
        main(["lmi", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "seconds for each search of P_psi (default 60;" in text and "'none'" in text


def test_progress_goes_to_stderr_not_to_the_json(capsys, monkeypatch):
    monkeypatch.setattr(imdob.cli.lmi, "PROGRESS_AFTER", 0.0)
    monkeypatch.setattr(imdob.cli.lmi, "PROGRESS_EVERY", 0.0)
    assert main(["lmi", "--json", *FAST]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["feasible"]
    lines = err.splitlines()
    assert lines and all(line.startswith("imdob lmi: searching P_psi on ") for line in lines)
    assert "of 12 pairs: round 1, iteration" in lines[0]


def test_inconclusive_search_text_says_so_with_bounds_and_reason(capsys):
    """Issue 14, item 8: no proof either way is not 'none (not even the nominal arm)'."""
    assert main(["lmi", "--samples", "8", "--time-limit", "1e-9"]) == 0
    out = capsys.readouterr().out
    assert "none (not even the nominal arm)" not in out
    assert "common P_psi on 8 pairs: inconclusive (no certificate either way: " in out
    assert "the time limit of 1e-09 s was reached" in out and "tried        Lyapunov P" in out
    scale = next(line for line in out.splitlines() if "admissible scale" in line)
    assert "none" not in scale and "stopped after" in scale  # its budget: 10 x 1e-9 s
    assert "for sigma small enough" in out


def test_time_limit_none_and_statement_in_json(capsys):
    d = run_json(capsys, "--time-limit", "none", *FAST)
    assert d["time_limit"] is None and d["proof"] == "certificate"
    assert d["statement"].startswith("Condition (15) concerns the fast subsystem")
    assert d["decay_rate"] > 0 and d["search"]["scaling_log2"]
