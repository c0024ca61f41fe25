"""A "not Hurwitz" proof rests on an exactly checked witness, at any mu (issue 23, section 2).

``eig`` of ``A_psi`` (eq. 14) moves its ``O(1)`` eigenvalues by about ``eps mu max(alpha)``:
at ``mu = 1e20`` it put the paper's configuration set at ``max Re eig = +2.7e4`` and "proved"
it not Hurwitz, where eq. (14) in 80-digit arithmetic gives ``-0.442``. The sweeps here compare
:mod:`imdob.robust.spectrum` and every ``imdob lmi`` verdict with an independent 80-digit
construction of eq. (14) (mpmath), and re-check every proof written with ``--check``.
"""

from __future__ import annotations

import functools
import json

import mpmath
import numpy as np
import pytest

from imdob.cli import main
from imdob.observer.fast_matrix import A_psi
from imdob.robust.certificate import check_certificate, exact_a_psi
from imdob.robust.lyapunov import common_lyapunov
from imdob.robust.sets import build_set
from imdob.robust.spectrum import instability_witness, max_real
from imdob.scenario.model import load_scenario

PAPER = load_scenario()
ALPHA = tuple(PAPER.observer("proposed").internal_model.alpha)
MUS = (1e1, 1e3, 1e6, 1e10, 1e14, 1e17, 1e20)
#: (set, set scale): Hurwitz, not Hurwitz in the slow part, not Hurwitz (the box).
SETS = (("configuration", 1.0), ("configuration", 10.0), ("box", 1.0))


def exact_max_real(M: np.ndarray, M_bar: np.ndarray, alpha, mu: float) -> float:
    """``max Re eig`` of eq. (14) built and solved in 80-digit arithmetic from the floats."""
    return _exact(M.tobytes(), M_bar.tobytes(), M.shape, tuple(alpha), float(mu))


@functools.cache  # about 1 s each; the sweeps meet the same pairs
def _exact(M_bytes: bytes, M_bar_bytes: bytes, shape, alpha, mu: float) -> float:
    M = np.frombuffer(M_bytes).reshape(shape)
    M_bar = np.frombuffer(M_bar_bytes).reshape(shape)
    with mpmath.workdps(80):
        n, nu = M.shape[0], len(alpha)
        M_inv = mpmath.matrix(M.tolist()) ** -1
        M_bar_inv = mpmath.matrix(M_bar.tolist()) ** -1
        m = mpmath.mpf(mu)
        A = mpmath.zeros(n * (nu + 1), n * (nu + 1))
        for i in range(n):
            for r in range(nu - 1):
                A[i * nu + r, i * nu + r + 1] = 1
            for r in range(nu):
                A[i * nu + r, n * nu + i] = m * mpmath.mpf(alpha[nu - 1 - r])
            for j in range(n):
                A[n * nu + i, j * nu] = -M_inv[i, j]
                A[n * nu + i, n * nu + j] = -m * (M_inv[i, j] + M_bar_inv[i, j])
        return float(max(mpmath.re(x) for x in mpmath.eig(A, left=False, right=False)))


@pytest.mark.parametrize("mu", MUS)
def test_spectrum_matches_80_digit_arithmetic(mu):
    """The deciding eigenvalue of every set, at every mu, to 1e-9 of the 80-digit one."""
    for name, scale in SETS:
        u = build_set(name, PAPER, 4, scale=scale)
        values = max_real(u.M, u.M_bar, ALPHA, mu)
        k = int(np.argmax(values))
        exact = exact_max_real(u.M[k], u.M_bar[k], ALPHA, mu)
        assert values[k] == pytest.approx(exact, rel=1e-9, abs=1e-9), (name, scale, mu)


def test_plain_eig_is_wrong_where_the_witness_rule_matters():
    """At mu = 1e20 eig of A_psi claims a Hurwitz pair unstable; the search does not prove it."""
    u = build_set("configuration", PAPER, 8)
    A = A_psi(u.M, u.M_bar, ALPHA, 1e20)
    plain = np.linalg.eigvals(A).real.max(axis=1)
    k = int(np.argmax(plain))
    assert exact_max_real(u.M[k], u.M_bar[k], ALPHA, 1e20) < -0.4
    assert instability_witness(u.M[k], u.M_bar[k], ALPHA, 1e20) is None  # Hurwitz: no witness
    generic = common_lyapunov(A)  # eig of the stack, witness checked against the float A
    assert generic.proof != "non_hurwitz" and generic.witness is None
    if plain[k] >= 0:  # the artefact (+1.6e4 with this machine's LAPACK)
        assert generic.status == "inconclusive"
        assert "no instability witness H survives the exact check" in generic.reason


@pytest.mark.parametrize("mu", MUS)
def test_lmi_sweep_never_proves_unstable_what_is_hurwitz(mu, tmp_path, capsys):
    """Every set at every mu and two sigma: a "not Hurwitz" proof holds in 80 digits, every
    proof written re-checks with ``--check`` (exit 0), and sigma (absent from eq. 14) changes
    nothing."""
    for name, scale in SETS:
        verdicts = set()
        for sigma in (1e-3, 0.1):
            scenario = tmp_path / f"s{sigma:g}.toml"
            scenario.write_text(f"[controller]\nsigma = {sigma!r}\n")
            path = tmp_path / f"{name}-{scale:g}-{sigma:g}.npz"
            common = ["--scenario", str(scenario), "--set", name, "--set-scale", str(scale),
                      "--samples", "4", "--mu", repr(mu)]  # fmt: skip
            assert main(["lmi", "--json", "--no-scale", *common, "--certificate", str(path)]) == 0
            d = json.loads(capsys.readouterr().out)
            verdicts.add((d["status"], d["proof"], d["hurwitz"]))
            with np.load(path) as data:
                stored = {key: data[key] for key in data.files}
            if d["proof"] == "non_hurwitz":
                k = int(stored["H_sample"])
                assert exact_max_real(stored["M"][k], stored["M_bar"][k], ALPHA, mu) > 0
            if d["proof"]:
                assert check_certificate(path)["holds"]
                assert main(["lmi", "--check", str(path), *common]) == 0
                capsys.readouterr()
            else:
                assert d["status"] in ("inconclusive", "feasible") and d["message"]
        assert len(verdicts) == 1, (name, scale, mu, verdicts)
        dense = build_set(name, PAPER, 4 * (4 - 1) + 1, scale=scale)  # the default grid
        k = d["max_real_eig_at"]["index"]
        exact = exact_max_real(dense.M[k], dense.M_bar[k], ALPHA, mu)
        assert d["max_real_eig"] == pytest.approx(exact, rel=1e-9, abs=1e-9)
        assert d["hurwitz"] is (exact < 0)


def test_exact_a_psi_is_eq_14():
    """The checker's exact matrix, rounded, is ``A_psi`` (eq. 14) to rounding."""
    u = build_set("configuration", PAPER, 3, scale=4.0)
    for M, M_bar in zip(u.M, u.M_bar, strict=True):
        columns = exact_a_psi(M, M_bar, ALPHA, 50.0)
        exact = np.zeros((len(columns), len(columns)))
        for j, column in enumerate(columns):
            for i, value in column.items():
                exact[i, j] = float(value)
        A = A_psi(M, M_bar, ALPHA, 50.0)
        assert np.abs(exact - A).max() <= 8 * np.finfo(float).eps * np.abs(A).max()


def test_witness_check_is_exact(tmp_path):
    """A witness is checked against eq. (14) of the stored numbers: tampering fails."""
    from imdob.robust.analysis import robust_analysis

    res = robust_analysis(PAPER, "box", samples=3, scale=False, mu=1e20)
    assert res.search.proof == "non_hurwitz"
    path = res.save_certificate(tmp_path / "box.npz")
    assert check_certificate(path)["holds"]
    with np.load(path) as data:
        arrays = {key: data[key] for key in data.files}
    hurwitz = build_set("configuration", PAPER, len(arrays["M"]))  # no witness can exist
    for change in ({"H": -arrays["H"]}, {"M": hurwitz.M, "M_bar": hurwitz.M_bar}):
        np.savez(tmp_path / "bad.npz", **(arrays | change))
        assert not check_certificate(tmp_path / "bad.npz")["holds"], change.keys()
