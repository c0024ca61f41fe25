"""Condition (15) at scale (issue 12): more frequencies, more joints, proofs both ways.

Independent references used here:

* exact arithmetic (mpmath, 60 digits) on the float ``P`` and ``A``: a Cholesky factor of
  ``-(P A + A^T P)`` exists, so the certificate holds exactly for those numbers, however badly
  ``P`` is scaled (``nu >= 15``: entries over thirty decades, beyond plain ``eigvalsh``);
* Shorten and Narendra (2003): two Hurwitz matrices whose difference has rank one have a
  common quadratic Lyapunov function iff their product has no negative real eigenvalue. For
  ``n = 1`` with a fixed ``m_bar``, ``A_psi`` is affine in ``1/m`` with a rank-one slope, so
  the ratio set's verdict is that of its two ends;
* plain numpy re-computation of dual certificates ``sum_k (A_k Z_k + Z_k A_k^T) > 0`` and of
  the instability witness ``H A + A^T H > 0``.
"""

from __future__ import annotations

import mpmath
import numpy as np
import pytest

import imdob.robust.certificate as certificate
from imdob.cli import main
from imdob.errors import InputError
from imdob.observer.fast_matrix import A_psi
from imdob.robust.analysis import robust_analysis
from imdob.robust.lyapunov import (
    common_lyapunov,
    decay_rates,
    lmi_margins,
    spd_extremes,
)
from imdob.robust.scale import admissible_scale
from imdob.robust.sets import (
    PANDA_INERTIA_RANGE,
    SETS,
    configuration_set,
    random_arm_set,
    ratio_set,
)
from imdob.scenario.model import load_scenario

PAPER = load_scenario()


def _frequencies(top: int):
    """The paper arm with frequencies 0, 1, ..., top (nu = 2 top + 1), alpha roots at -1."""
    nu = 2 * top + 1
    return PAPER.replace_observer(
        "proposed",
        frequencies=tuple(float(w) for w in range(top + 1)),
        alpha_poles=(-1.0 + 0j,) * nu,
    )


#: nu = 3 (frequencies 0 and 1), mu = 5: sets on both sides of the boundary are resolvable.
SMALL = PAPER.replace_observer(
    "proposed", frequencies=(0.0, 1.0), alpha_poles=(-1.0 + 0j,) * 3, mu=5.0
)


def _exact_negative_definite(P: np.ndarray, A: np.ndarray) -> bool:
    """Cholesky of -(P A + A^T P) in 60-digit arithmetic on the float entries (exact input)."""
    with mpmath.workdps(60):
        Pm, Am = mpmath.matrix(P.tolist()), mpmath.matrix(A.tolist())
        X = -(Pm * Am + Am.T * Pm)
        try:
            mpmath.cholesky(X)
        except ValueError:
            return False
        return True


def _exact_margin(P: np.ndarray, A: np.ndarray) -> float:
    """lambda_min(-(P A + A^T P)) in 60-digit arithmetic."""
    with mpmath.workdps(60):
        Pm, Am = mpmath.matrix(P.tolist()), mpmath.matrix(A.tolist())
        return float(min(mpmath.eigsy(-(Pm * Am + Am.T * Pm), eigvals_only=True)))


# ------------------------------------------------------------ more frequencies: nu = 15, 21
@pytest.mark.parametrize("top", [7, pytest.param(10, marks=pytest.mark.slow)], ids=["nu15", "nu21"])
def test_paper_arm_with_more_frequencies_certified_and_checked_exactly(top, tmp_path):
    """nu = 15 and 21 (alpha roots at -1: every A_psi Hurwitz, max Re -0.385 and -0.186):
    inconclusive before the balancing, now a certificate, verified on the denser grid and on
    an independent one, and exactly (60 digits) at the worst samples of the latter."""
    scenario = _frequencies(top)
    res = robust_analysis(scenario, "configuration", 72, scale=False)
    assert res.hurwitz.hurwitz and res.feasible and res.verification.holds
    assert res.search.proof == "certificate" and res.search.decay > 0
    other = configuration_set(scenario, 97)  # shares only q2 = 0 and pi with the search grid
    A = A_psi(other.M, other.M_bar, res.alpha, res.mu)
    margins = lmi_margins(res.P, A)
    assert margins.min() > 0
    for k in np.argsort(margins)[:2]:
        assert _exact_negative_definite(res.P, A[k])
    # the equilibrated margin is the exact one (plain eigvalsh cannot see it at this scaling)
    k = int(np.argmin(margins))
    assert margins[k] == pytest.approx(_exact_margin(res.P, A[k]), rel=1e-6)
    low, high = spd_extremes(res.P)
    assert high / low > 1e9  # the scaling plain arithmetic would not survive
    path = res.save_certificate(tmp_path / "cert.npz")
    check = certificate.check_certificate(path)
    assert check["holds"] and check["proof"] == "certificate" and check["worst_lmi_eig"] < 0


def test_margins_of_a_badly_scaled_p_against_exact_arithmetic():
    """A certificate's shape: P = D^-1 Pb D^-1, A = D Ab D^-1 with D over 12 decades and a
    well-conditioned balanced pair (Pb, Ab). lmi_margins, spd_extremes and decay_rates match
    60-digit arithmetic on the float entries; plain eigvalsh of P A + A^T P is off."""
    rng = np.random.default_rng(11)
    N = 8
    Ab = rng.standard_normal((N, N)) - 4.0 * np.eye(N)
    assert np.linalg.eigvals(Ab).real.max() < 0
    X = rng.standard_normal((N, N))
    Q = X @ X.T + 0.1 * np.eye(N)  # Pb Ab + Ab^T Pb = -Q, not diagonal
    Pb = np.linalg.solve(np.kron(np.eye(N), Ab.T) + np.kron(Ab.T, np.eye(N)),
                         -Q.reshape(-1)).reshape(N, N)  # fmt: skip
    Pb = 0.5 * (Pb + Pb.T)
    D = 10.0 ** rng.permutation(np.linspace(0, 12, N))  # graded, in no particular order
    P, A = Pb / D[:, None] / D[None, :], D[:, None] * Ab / D[None, :]
    exact = _exact_margin(P, A)
    assert lmi_margins(P, A[None])[0] == pytest.approx(exact, rel=1e-9)
    plain = np.linalg.eigvalsh(-(P @ A + A.T @ P))[0]
    assert abs(plain - exact) > 1e-2 * abs(exact)
    with mpmath.workdps(60):
        eig = sorted(float(x) for x in mpmath.eigsy(mpmath.matrix(P.tolist()), eigvals_only=True))
    low, high = spd_extremes(P)
    assert low == pytest.approx(eig[0], rel=1e-9) and high == pytest.approx(eig[-1], rel=1e-12)
    # coordinate-free: the same pencil in the balanced coordinates, where plain numpy works
    rate = float(np.linalg.eigvals(np.linalg.solve(Pb, -(Pb @ Ab + Ab.T @ Pb))).real.min())
    assert decay_rates(P, A[None])[0] == pytest.approx(rate, rel=1e-8)


# ---------------------------------------------------------- proofs both ways, references
def _product_has_negative_real_eigenvalue(lo: float, hi: float, alpha, mu: float) -> bool:
    A1, A2 = A_psi([[lo]], [[1.0]], alpha, mu), A_psi([[hi]], [[1.0]], alpha, mu)
    ev = np.linalg.eigvals(A1 @ A2)
    real = np.abs(ev.imag) <= 1e-9 * np.abs(ev).max()
    return bool(np.any(real & (ev.real < 0)))


@pytest.mark.parametrize(
    "band", [(0.5, 2.0), (0.01, 3.0), (0.001, 2.0), (0.5, 4.0), (0.1, 4.0), (2.0, 6.0)]
)
def test_ratio_verdict_matches_shorten_narendra(band):
    """n = 1, nu = 3 (A_psi Hurwitz for m/m_bar < 6.5): our verdict (certificate or dual
    proof) equals the rank-one theorem's; the boundary lies between 3 and 4 for these bands."""
    u = ratio_set(SMALL, 12, band=band)
    alpha = SMALL.observer("proposed").internal_model.alpha
    A = A_psi(u.M, u.M_bar, alpha, SMALL.observer("proposed").mu)
    assert np.linalg.eigvals(A).real.max() < 0  # all Hurwitz: the LMI decides alone
    res = common_lyapunov(A)
    cqlf = not _product_has_negative_real_eigenvalue(*band, alpha, SMALL.observer("proposed").mu)
    assert res.status == ("feasible" if cqlf else "infeasible")
    assert res.proof == ("certificate" if cqlf else "dual")


def test_dual_certificate_file_rechecked_and_tampering_detected(tmp_path):
    """nu = 3, configuration set at scale 15.5: no P, proved by dual matrices stored as
    factors; numpy re-derives G > 0 from the file; other factors or samples break it."""
    res = robust_analysis(SMALL, "configuration", 24, scale=False, set_scale=15.5)
    assert res.hurwitz.hurwitz and res.search.status == "infeasible"
    assert res.search.proof == "dual" and res.P is None
    path = res.save_certificate(tmp_path / "dual.npz")
    with np.load(path) as data:
        arrays = {key: data[key] for key in data.files}
    V, samples = arrays["Z_factor"], arrays["Z_samples"]
    A = np.array([certificate.a_psi(m, mb, arrays["alpha"], float(arrays["mu"]))
                  for m, mb in zip(arrays["M"], arrays["M_bar"], strict=True)])  # fmt: skip
    G = sum(A[k] @ v @ v.T + v @ v.T @ A[k].T for k, v in zip(samples, V, strict=True))
    g = np.diag(G) ** -0.5
    assert np.linalg.eigvalsh(g[:, None] * G * g[None, :])[0] > 1e-6
    check = certificate.check_certificate(path)
    assert check["holds"] and check["proof"] == "dual" and check["G_min_eig"] > 0
    for name, change in (
        ("shifted", {"Z_samples": (samples + 1) % len(A)}),
        ("other", {"Z_factor": np.repeat(np.eye(V.shape[1])[None], len(V), axis=0)}),
    ):
        np.savez(tmp_path / f"{name}.npz", **{**arrays, **change})
        bad = certificate.check_certificate(tmp_path / f"{name}.npz")
        assert not bad["holds"] and bad["worst_sample"] is not None, name
        assert "not positive definite" in bad["detail"]


def test_scale_bisection_brackets_the_boundary_by_proofs_on_both_sides():
    """'a P exists at s_lo (certificate), none at s_hi (dual certificate)' within rtol."""
    res = admissible_scale(SMALL, "configuration", 24)
    lo, hi = res.admissible, res.proved_inadmissible
    assert lo is not None and hi is not None and lo < hi <= lo * (1 + 2 * res.rtol)
    assert res.entry(lo)["proof"] == "certificate" and res.entry(hi)["proof"] == "dual"
    assert res.summary() == (
        f"a common P_psi exists up to s = {lo:.4g} (certificate); "
        f"none at s = {hi:.4g} (dual certificate Z)"
    )
    assert hi < res.hurwitz_limit  # the LMI fails before A_psi does: the dual decides


def test_paper_bracket_names_what_is_proved_and_what_is_not():
    """nu = 7: beyond s = 7.19 the EVP value is ~0 (weak infeasibility, as Clarabel sees it):
    the bracket's upper side is the first scale that is not Hurwitz, and the scales between
    are listed as inconclusive rather than called 'no P'."""
    res = admissible_scale(PAPER, "configuration", 24)
    assert res.entry(res.admissible)["proof"] == "certificate"
    assert res.entry(res.proved_inadmissible)["proof"] == "non_hurwitz"
    assert res.proved_inadmissible > res.hurwitz_limit
    assert res.inconclusive and all(res.admissible < s < res.proved_inadmissible
                                    for s in res.inconclusive)  # fmt: skip
    assert "(A_psi not Hurwitz); inconclusive at s = " in res.summary()


def test_inconclusive_at_every_scale_is_not_called_none():
    """Issue 14, item 8: a search that proves nothing is not 'none (not even the nominal
    arm)'; the summary says inconclusive, at which scale, with both bounds and the reason,
    and names the first scale that is proved (not Hurwitz: that needs no search)."""
    res = admissible_scale(PAPER, "configuration", 8, time_limit=1e-9)
    assert res.admissible is None and res.entry(0.0)["status"] == "inconclusive"
    assert res.entry(res.proved_inadmissible)["proof"] == "non_hurwitz"
    text = res.summary()
    assert text.startswith("inconclusive: no proof either way at s = 0: ")
    assert "time limit of 1e-09 s" in text and "margin (balanced coordinates) is in [" in text
    assert f"; none at s = {res.proved_inadmissible:.4g} (A_psi not Hurwitz)" in text
    assert "nominal arm" not in text


def test_budget_stops_the_bisection_and_says_so():
    res = admissible_scale(PAPER, "ratio", 8, budget=0.0)
    assert res.tested == () and res.stopped.startswith("stopped after")
    assert res.summary() == f"nothing tested; {res.stopped}"


# ------------------------------------------------------------------- cheap candidates
def test_a_known_certificate_is_tried_first_and_ends_the_search():
    u = configuration_set(PAPER, 24)
    A = A_psi(
        u.M, u.M_bar, PAPER.observer("proposed").internal_model.alpha, PAPER.observer("proposed").mu
    )
    first = common_lyapunov(A)
    again = common_lyapunov(A, candidates=[first.P])
    assert again.found and again.iterations == 0 and again.tried[0]["method"] == "given P"
    assert again.tried[0]["violated"] == 0
    seen = []
    common_lyapunov(A, progress=seen.append)
    assert seen and seen[-1].samples == 24 and seen[-1].iteration == first.iterations


# ------------------------------------------------------------------ seven joints, 512 pairs
def test_random_arm_set_is_reproducible_with_a_panda_like_spread():
    u = random_arm_set(40, seed=3, mismatch=0.2)
    again = random_arm_set(10, seed=3, mismatch=0.2)
    assert np.array_equal(u.M[:10], again.M) and np.array_equal(u.M_bar[:10], again.M_bar)
    assert not np.allclose(random_arm_set(10, seed=4, mismatch=0.2).M, again.M)
    assert u.M.shape == (40, 7, 7) and np.linalg.eigvalsh(u.M).min() > 0
    low, high = np.array(PANDA_INERTIA_RANGE).T
    diag = np.diagonal(u.M_bar, axis1=1, axis2=2)
    assert np.all((diag >= low * (1 - 1e-12)) & (diag <= high * (1 + 1e-12)))
    ratios = np.linalg.eigvals(np.linalg.solve(u.M_bar, u.M)).real
    assert ratios.min() >= 1 / 1.2 - 1e-9 and ratios.max() <= 1.2 + 1e-9
    assert ratios.max() > 1.15 and ratios.min() < 1 / 1.15  # the band is used
    scaled = random_arm_set(10, seed=3, mismatch=0.2, scale=2.0)
    r2 = np.sort(np.linalg.eigvals(np.linalg.solve(scaled.M_bar, scaled.M)).real, axis=1)
    r1 = np.sort(np.linalg.eigvals(np.linalg.solve(again.M_bar, again.M)).real, axis=1)
    assert np.allclose(r2, r1**2)


@pytest.mark.slow
def test_seven_joints_certified_and_checked_exactly():
    """n = 7, nu = 7 (P 56 x 56, 1595 unknowns), 16 random pairs: a certificate, exact at its
    worst sample; the numpy-only file check agrees. (Random pairs are a sample, not a smooth
    family: a P for some pairs need not hold for new ones; the benchmark reports how many.)"""
    searched = random_arm_set(16, seed=0, mismatch=0.2)
    alpha, mu = PAPER.observer("proposed").internal_model.alpha, PAPER.observer("proposed").mu
    A = A_psi(searched.M, searched.M_bar, alpha, mu)
    res = common_lyapunov(A)
    assert res.found and res.margins.min() > 0 and res.proof == "certificate"
    assert _exact_negative_definite(res.P, A[int(np.argmin(res.margins))])
    arrays = {"M": searched.M, "M_bar": searched.M_bar, "alpha": np.array(alpha)}
    check = certificate.check_arrays(
        arrays | {"mu": np.array(mu), "P": res.P * 2.0 / res.margins.min()}
    )
    assert check["holds"] and check["n_samples"] == 16


def test_registry_is_the_one_source_of_set_names(capsys):
    assert SETS.names == ("configuration", "box", "ratio")
    with pytest.raises(SystemExit):
        main(["lmi", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for name in SETS.names:
        assert f"{name} (" in text and f"{name} {SETS[name].samples}" in text
    assert main(["lmi", "--set", "cube"]) == 2
    assert SETS.listing() in capsys.readouterr().err


def test_configuration_set_of_a_urdf_arm(capsys, tmp_path):
    """A URDF arm (the Panda template): random configurations within the joint limits, the
    actual and nominal M(q) at each; the two-link sets refuse it in one line."""
    pytest.importorskip("pinocchio")
    assert main(["scenario", "--robot", "panda"]) == 0
    path = tmp_path / "panda.toml"
    path.write_text(capsys.readouterr().out)
    scenario = load_scenario(path)
    u = configuration_set(scenario, 6)
    assert u.M.shape == (6, 7, 7) and u.axis == "sample" and "7 joints" in u.description
    low, high = scenario.arm("actual").position_limits
    q = np.array([[u.where[f"q{j + 1}"][k] for j in range(7)] for k in range(6)])
    assert np.all((q >= low) & (q <= high))
    assert np.allclose(u.M[3], scenario.arm("actual").inertia(q[3]))
    assert np.array_equal(configuration_set(scenario, 9).M[:6], u.M)
    for name in ("box", "ratio"):
        with pytest.raises(InputError, match="two-link arm"):
            SETS[name].build(scenario, 4)
