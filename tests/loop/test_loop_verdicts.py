"""Verdicts of ``imdob loop`` (issue 14, items 3, 4, 7): one per loop, from the closed-loop poles.

Every verdict is checked by an independent route: the eigenvalues of a state matrix assembled
here from the paper's equations in other coordinates, either realization (11) itself (states
``q, q', zeta, chi``, entries up to ``sigma^-nu``) solved in 130-180 digits with mpmath, or the
eta coordinates (states ``q, q', zeta, eta``) in double precision where that is accurate
(``sigma >= 1e-3``: slow poles to ``~1e-10`` relative, measured against mpmath); the admissible
scale also against a bisection on ``eig(A_psi)`` along a geodesic computed with SciPy's
fractional matrix powers.
"""

from __future__ import annotations

import json
import re
import textwrap

import mpmath as mp
import numpy as np
import pytest
from matplotlib.figure import Figure
from scipy.linalg import fractional_matrix_power

from imdob.cli import main
from imdob.errors import InputError
from imdob.loop import figures
from imdob.loop.analysis import loop_analysis
from imdob.loop.fast import inertia_ratio_limit
from imdob.loop.linear import LinearLoop
from imdob.loop.margins import loop_margins
from imdob.loop.poles import DECOUPLED, EIGENVALUES, closed_loop_poles, inertia_scale
from imdob.observer import OBSERVERS
from imdob.observer.chen import chen_gain
from imdob.observer.fast_matrix import A_psi
from imdob.observer.filter import alpha_from_poles
from imdob.scenario.model import load_scenario

PAPER = load_scenario()
#: The observers whose verdicts issue 14 is about (the others have their own tests).
PAPER_OBSERVERS = ("proposed", "chen")
M2_TOML = textwrap.dedent(
    """\
    # the paper scenario with a heavier second link: per joint fine, coupled unstable
    [plant.actual]
    m2 = 5.0
    """
)


@pytest.fixture(scope="module")
def heavy(tmp_path_factory):
    path = tmp_path_factory.mktemp("scenarios") / "m2.toml"
    path.write_text(M2_TOML)
    return path


# ------------------------------------------------------------------ independent state matrices
def chi_matrix(loop: LinearLoop, dps: int) -> mp.matrix:
    """The proposed loop in physical time from realization (11): states ``q, q', zeta, chi``.

    docs/theory.md, section 4: ``zeta' = (mu / sigma) M-bar^-1 (q' - zeta)``; ``tau_p-hat = M-bar
    zeta'``;
    ``chi' = (A_nu - Delta^-1 alpha^fl C_nu) chi + (Delta^-1 alpha^fl - delta^fl) tau``;
    ``tau = M-bar (-kp q - kd q') - tau_p-hat + C_nu chi``; ``q'' = M^-1 tau``.
    """
    with mp.workdps(dps):
        obs = loop.observer("proposed")
        n, im, mu = loop.n, obs.internal_model, obs.mu
        nu, sig = im.nu, mp.mpf(obs.sigma)
        M, Mb = mp.matrix(loop.M.tolist()), mp.matrix(loop.M_bar.tolist())
        a_fl = [mp.mpf(a) for a in im.alpha[::-1]]
        d_fl = [mp.mpf(d) for d in im.disturbance.delta_fl]
        size = 3 * n + n * nu
        q, dq, ze, ch = 0, n, 2 * n, 3 * n
        zeta = mp.zeros(n, size)  # zeta' as a row block
        tau = mp.zeros(n, size)
        Mbi = Mb**-1
        for i in range(n):
            for j in range(n):
                zeta[i, dq + j] += mu / sig * Mbi[i, j]
                zeta[i, ze + j] -= mu / sig * Mbi[i, j]
                tau[i, q + j] -= loop.kp * Mb[i, j]
                tau[i, dq + j] -= loop.kd * Mb[i, j]
            tau[i, ch + i * nu] += 1
        tau -= Mb * zeta
        acc = M**-1 * tau
        A = mp.zeros(size, size)
        for i in range(n):
            A[q + i, dq + i] = 1
            for c in range(size):
                A[dq + i, c] = acc[i, c]
                A[ze + i, c] = zeta[i, c]
            base = ch + i * nu
            for r in range(nu):
                if r + 1 < nu:
                    A[base + r, base + r + 1] += 1
                A[base + r, base] -= a_fl[r] / sig ** (r + 1)
                b = a_fl[r] / sig ** (r + 1) - d_fl[r]
                for c in range(size):
                    A[base + r, c] += b * tau[i, c]
        return A


def mp_poles(loop: LinearLoop) -> np.ndarray:
    """Eigenvalues of :func:`chi_matrix` with enough digits for its ``sigma^-nu`` entries."""
    obs = loop.observer("proposed")
    dps = 40 + 10 * obs.internal_model.nu + 7 * int(-np.log10(obs.sigma))
    with mp.workdps(dps):
        values = mp.eig(chi_matrix(loop, dps), left=False, right=False)
    return np.array([complex(v) for v in values])


def eta_matrix(loop: LinearLoop) -> np.ndarray:
    """The proposed loop in physical time, states ``q, q', zeta, eta`` (double precision).

    ``sigma eta' = (A_nu - alpha^fl C_nu) eta + (alpha^fl - Delta_sigma delta^fl) tau``,
    written here from the coefficients (not the library's realization).
    """
    obs = loop.observer("proposed")
    n, im, sig, mu = loop.n, obs.internal_model, obs.sigma, obs.mu
    nu = im.nu
    a_fl = np.array(im.alpha[::-1])
    F = np.eye(nu, k=1)
    F[:, 0] -= a_fl
    G = a_fl - sig ** np.arange(1, nu + 1) * im.disturbance.delta_fl
    size = 3 * n + n * nu
    zeta = np.zeros((n, size))
    tau = np.zeros((n, size))
    Mbi = np.linalg.inv(loop.M_bar)
    zeta[:, n : 2 * n] = mu / sig * Mbi
    zeta[:, 2 * n : 3 * n] = -mu / sig * Mbi
    tau[:, :n] = -loop.kp * loop.M_bar
    tau[:, n : 2 * n] = -loop.kd * loop.M_bar
    for i in range(n):
        tau[i, 3 * n + i * nu] = 1.0
    tau -= loop.M_bar @ zeta
    A = np.zeros((size, size))
    A[:n, n : 2 * n] = np.eye(n)
    A[n : 2 * n] = np.linalg.solve(loop.M, tau)
    A[2 * n : 3 * n] = zeta
    for i in range(n):
        rows = slice(3 * n + i * nu, 3 * n + (i + 1) * nu)
        A[rows, rows] += F / sig
        A[rows] += np.outer(G, tau[i]) / sig
    return A


def chen_matrix(loop: LinearLoop) -> np.ndarray:
    """Chen's loop from [11] linearised: ``z' = -L z - L (tau + X q')``, ``d-hat = z + X q'``,
    ``tau = M-bar (-kp q - kd q') - d-hat``; states ``q, q', z``."""
    n = loop.n
    X = chen_gain(loop.observer("chen").c, n)
    Lc = X @ np.linalg.inv(loop.M_bar)
    tau = np.hstack([-loop.kp * loop.M_bar, -loop.kd * loop.M_bar - X, -np.eye(n)])
    z = -Lc @ (tau + np.hstack([np.zeros((n, n)), X, np.zeros((n, n))])) - np.hstack(
        [np.zeros((n, 2 * n)), Lc]
    )
    top = np.hstack([np.zeros((n, n)), np.eye(n), np.zeros((n, n))])
    return np.vstack([top, np.linalg.solve(loop.M, tau), z])


def geodesic(M_bar: np.ndarray, M: np.ndarray, s: float) -> np.ndarray:
    root = np.real(fractional_matrix_power(M_bar, 0.5))
    inv = np.real(fractional_matrix_power(M_bar, -0.5))
    return root @ np.real(fractional_matrix_power(inv @ M @ inv, s)) @ root


def matched(a: np.ndarray, b: np.ndarray) -> float:
    """Largest relative distance from a value of ``a`` to its nearest in ``b`` (both ways)."""
    one = max(np.min(np.abs(b - z)) / abs(z) for z in a)
    two = max(np.min(np.abs(a - z)) / abs(z) for z in b)
    return float(max(one, two))


# ------------------------------------------------------------------ the poles
@pytest.mark.parametrize("sigma", [1e-3, 1e-6, 1e-10])
def test_poles_equal_the_eigenvalues_of_realization_11_in_high_precision(sigma):
    """The slow poles are ``-5 sigma`` in ``p``: plain double-precision eigenvalues of the
    stretched matrix lose them (2e-4 relative at 1e-10, the wrong sign at 1e-20); the
    decoupled route keeps 1e-13 (measured <= 1.2e-13 against 130-180 digits), hence 1e-11."""
    loop = LinearLoop.from_scenario(PAPER.replace_observer("proposed", sigma=sigma))
    ours = closed_loop_poles(loop)
    assert ours.method == DECOUPLED and ours.stable
    assert matched(ours.poles, mp_poles(loop)) < 1e-11


def test_poles_where_sigma_is_too_large_to_decouple():
    """At sigma = 0.1 the fast-manifold iteration does not contract; plain eigenvalues (here
    accurate: measured 2e-12 against the eta matrix) are used."""
    loop = LinearLoop.from_scenario(PAPER.replace_observer("proposed", sigma=0.1))
    ours = closed_loop_poles(loop)
    assert ours.method == EIGENVALUES
    assert matched(ours.poles, np.linalg.eigvals(eta_matrix(loop))) < 1e-9


def test_chen_and_inner_loop_poles():
    loop = LinearLoop.from_scenario(PAPER)
    chen = closed_loop_poles(loop, "chen")
    assert matched(chen.poles, np.linalg.eigvals(chen_matrix(loop))) < 1e-12
    # tau_r frozen: the zeros of det(I + L); L = X M^-1 / s for Chen, so eig(-X M^-1)
    inner = closed_loop_poles(loop, "chen", outer=False)
    X = chen_gain(loop.observer("chen").c, loop.n)
    assert matched(inner.poles, np.linalg.eigvals(-X @ np.linalg.inv(loop.M))) < 1e-12
    # proposed: det(a I + K) vanishes at every inner pole (relative to its size nearby)
    inner = closed_loop_poles(loop, "proposed", outer=False)
    for lam in inner.poles:
        a, K = loop.factors(np.array([lam, lam * (1 + 1e-3)]))
        det = np.linalg.det(a[:, None, None] * np.eye(2) + K)
        assert abs(det[0]) < 1e-6 * abs(det[1])


# ------------------------------------------------------------------ item 4: small sigma
SWEEP = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1.5e-8, 9e-9, 1e-9, 1e-10)


@pytest.fixture(scope="module")
def sweep():
    out = {}
    for sigma in SWEEP:
        loop = LinearLoop.from_scenario(PAPER.replace_observer("proposed", sigma=sigma))
        loops = (loop.joint(0), loop.joint(1), loop)
        out[sigma] = {
            (obs, outer): sum((loop_margins(lp, obs, outer=outer) for lp in loops), ())
            for obs in PAPER_OBSERVERS
            for outer in (False, True)
        }
    return out


def test_verdicts_do_not_flip_as_sigma_shrinks(sweep):
    """Main reported the proposed rows unstable from sigma = 9e-9 on and Chen's (which do not
    depend on sigma) at 1e-9, while the closed loop stayed stable."""
    for sigma, rows in sweep.items():
        for key, found in rows.items():
            for m in found:
                assert m.stable and m.max_real_pole < 0, (sigma, key, m.label)
                assert m.nyquist_agrees and m.closed_loop_rhp_poles == 0, (sigma, key, m.label)
                assert m.open_loop_rhp_poles == 0 and not m.notes


def test_margins_move_by_order_sigma_and_chens_not_at_all(sweep):
    """The proposed margins tend to the fast-loop limit like sigma (measured 2.8e-3 relative
    from 1e-3 to 1e-10); Chen's loop does not contain sigma: the same margins to rounding."""
    ref = sweep[1e-10]
    for sigma, rows in sweep.items():
        for key, found in rows.items():
            for m, r in zip(found, ref[key], strict=True):
                rtol = 1e-9 if key[0] == "chen" else 5 * sigma
                assert m.gain_margin == pytest.approx(r.gain_margin, rel=rtol)
                assert m.phase_margin == pytest.approx(r.phase_margin, rel=max(rtol, 1e-12))


def test_the_slow_poles_stay_resolved(sweep):
    """The slowest pole of the whole loop is computed torque's -5 1/s, shifted by O(sigma)."""
    for sigma, rows in sweep.items():
        for m in rows[("proposed", True)]:
            assert abs(m.max_real_pole + 5.0) < 5 * sigma


def test_extreme_sigma_keeps_the_nyquist_check_and_the_verdict():
    """sigma = 1e-40 (allowed: sigma^nu = 1e-280 is normal): |s|^nu overflows on the contour,
    but 1 - Q_chi is a product of ratios that tend to 1 (issue 23), so margins and counts are
    those of any sigma (the fast loop's, scaled by 1 / sigma); the poles decide (-5 1/s)."""
    loop = LinearLoop.from_scenario(PAPER.replace_observer("proposed", sigma=1e-40))
    (m,) = loop_margins(loop.joint(0), outer=True)
    assert m.stable and m.nyquist_agrees and m.nyquist_count == 0 and not m.notes
    assert m.gain_margin == pytest.approx(0.47247, rel=1e-4)
    assert abs(m.max_real_pole + 5.0) < 1e-12


# ------------------------------------------------------------------ item 3: the coupled arm
@pytest.fixture(scope="module")
def heavy_analysis(heavy):
    return loop_analysis(load_scenario(heavy))


def test_per_joint_limits_are_not_sufficient_for_the_coupled_arm(heavy_analysis):
    a = heavy_analysis
    for j in a.inertia:  # the trap: every joint below its own limit ...
        assert j.ratio < j.limit.limit
    for m in a.margins["proposed L_full"][:2]:  # ... and each joint alone stable
        assert m.stable and m.nyquist_agrees
    # ... but the coupled loop is not: +23.9 1/s, as realization (11) in 130 digits says
    ref = mp_poles(a.loop)
    assert ref.real.max() == pytest.approx(23.918, abs=1e-3)
    assert a.poles["proposed"].max_real == pytest.approx(ref.real.max(), rel=1e-10)
    assert (a.stable["proposed"], a.stable["chen"]) == (False, True)
    for m in a.loop_rows("proposed L_full"):
        assert not m.stable and m.nyquist_agrees and m.closed_loop_rhp_poles == 2
    assert a.verdict("proposed")["unstable_poles"] == 2


def test_admissible_scale_of_the_coupled_loop(heavy_analysis):
    """The headline: the actual arm (s = 1) is past the coupled loop's admissible scale. The
    bracket [admissible, inadmissible] (1e-6 wide) is checked by the eta-coordinate matrix
    0.1% either side, where the crossing pole's real part is +-0.3 1/s (eig error < 1e-6)."""
    r = heavy_analysis.scale["proposed"]
    assert 0.9 < r.admissible < 1.0 and not r.actual_stable
    assert r.inadmissible - r.admissible <= 1e-6 * r.inadmissible
    loop = heavy_analysis.loop
    for s, stable in ((0.999 * r.admissible, True), (1.001 * r.inadmissible, False)):
        scaled = loop.with_inertia(geodesic(loop.M_bar, loop.M, s), "scaled")
        assert (np.linalg.eigvals(eta_matrix(scaled)).real.max() < 0) == stable
    chen = heavy_analysis.scale["chen"]
    assert chen.actual_stable and chen.admissible > 1
    assert r.to_dict()["tested"][0] == {"scale": 0.0, "max_real_pole": pytest.approx(-5, abs=0.01)}


def test_admissible_scale_tends_to_the_hurwitz_limit_of_a_psi():
    """As sigma -> 0 the coupled loop's scale tends to the first s where A_psi (eq. 14) at
    (M_s, M-bar) loses Hurwitz (bisected here): measured 2.8e-3, 2.8e-4, 2.9e-6 relative at
    sigma = 1e-3, 1e-4, 1e-6 (first order in sigma)."""
    loop = LinearLoop.from_scenario(PAPER)
    obs = loop.observer("proposed")

    def hurwitz(s: float) -> bool:
        Ms = geodesic(loop.M_bar, loop.M, s)
        A = A_psi(Ms, loop.M_bar, obs.internal_model.alpha, obs.mu)
        return np.linalg.eigvals(A).real.max() < 0

    lo, hi = 1.0, 64.0
    while hi - lo > 1e-9:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if hurwitz(mid) else (lo, mid)
    for sigma in (1e-3, 1e-6):
        found = inertia_scale(
            LinearLoop.from_scenario(PAPER.replace_observer("proposed", sigma=sigma))
        )
        assert found.observer == "proposed"
        assert found.admissible == pytest.approx(lo, rel=4 * sigma)


def test_cli_text_leads_with_the_coupled_answer(heavy, capsys):
    code = main(["loop", "--scenario", str(heavy)])
    out = capsys.readouterr().out
    assert code == 0
    head = out.split("\n\n")[0]
    line = next(x for x in head.splitlines() if x.startswith("  proposed (internal model):"))
    assert line.endswith("UNSTABLE, max Re pole 23.92 1/s (Nyquist agrees)")
    assert "s < 0.9504 (first pole crossing into Re >= 0, bracketed to 1e-06)" in head
    assert "the actual arm (s = 1) is OUTSIDE" in head
    assert "not sufficient for the coupled arm" in out
    row = next(line for line in out.splitlines() if "coupled arm, loop 1 at a time" in line)
    assert row.count("UNSTABLE (Nyquist agrees)") == 2
    row = next(line for line in out.splitlines() if "joint 1 alone (decoupled SISO)" in line)
    assert row.count("stable (Nyquist agrees)") == 2
    code = main(["loop", "--scenario", str(heavy), "--json"])
    data = json.loads(capsys.readouterr().out)
    assert data["verdict"]["proposed"]["stable"] is False
    assert data["verdict"]["proposed"]["nyquist_agrees"] is True
    assert data["admissible_scale"]["proposed"]["actual_stable"] is False
    assert data["closed_loop_stable"]["proposed"] is False
    assert data["closed_loop_stable"]["chen"] is True


# ------------------------------------------------------------------ item 7: designs that fail
def test_fifteen_frequencies_is_a_result():
    """nu = 29: main crashed in python-control's Nyquist (NaN encirclements). Now: unstable, as
    the eta-coordinate matrix says (max Re 972 1/s, eig error < 1e-3 there); joint 1 alone is
    unstable too, so loop 2 at a time has P = 2 open-loop poles in the right half-plane."""
    scenario = PAPER.replace_observer(
        "proposed", frequencies=tuple(float(k) for k in range(15)), alpha_poles=(-1,) * 29
    )
    loop = LinearLoop.from_scenario(scenario)
    ref = np.linalg.eigvals(eta_matrix(loop)).real.max()
    poles = closed_loop_poles(loop)
    assert poles.max_real == pytest.approx(ref, rel=1e-8) and ref > 900
    rows = loop_margins(loop, outer=True)
    assert [(m.nyquist_count, m.open_loop_rhp_poles) for m in rows] == [(2, 0), (0, 2)]
    assert all(m.closed_loop_rhp_poles == poles.unstable == 2 for m in rows)


def test_a_slow_alpha_pair_is_a_result():
    """alpha roots -0.01 +- 5j (Hurwitz): main refused it as bad input, because for small
    mu / m-bar (the inertia-ratio curve goes down to 0.17) the fast loop is unstable already at
    m / m-bar = 1e-3, where the limit's search started. It now searches below: at mu / m-bar =
    0.25 the limit is 3.7e-4, Nyquist and eig(A_psi) agree, and the loop is unstable as its
    poles say."""
    roots = [-0.01 + 5j, -0.01 - 5j, -1, -1, -1, -1, -1]
    alpha = alpha_from_poles(roots)
    limit = inertia_ratio_limit(0.25, alpha)
    r = limit.limit_eig
    assert 0 < r < 1e-3 and limit.relative_agreement < 1e-9
    below = np.linalg.eigvals(A_psi([[r * (1 - 1e-6)]], [[1.0]], alpha, 0.25)).real.max()
    above = np.linalg.eigvals(A_psi([[r * (1 + 1e-6)]], [[1.0]], alpha, 0.25)).real.max()
    assert below < 0 < above
    loop = LinearLoop.from_scenario(PAPER.replace_observer("proposed", alpha_poles=tuple(roots)))
    assert closed_loop_poles(loop).max_real == pytest.approx(
        np.linalg.eigvals(eta_matrix(loop)).real.max(), rel=1e-8
    )
    assert not closed_loop_poles(loop).stable


# ------------------------------------------------------------------ issue 9: the shape
def test_observers_are_one_registry():
    """The loop's observers are the registry's (imdob.observer.OBSERVERS), one instance each;
    an unknown name or an object that is not a registered observer is one line."""
    loop = LinearLoop.from_scenario(PAPER)
    assert tuple(o.name for o in loop.observers) == OBSERVERS.names
    assert OBSERVERS.names[:2] == PAPER_OBSERVERS
    names = ", ".join(OBSERVERS.names)
    message = f"observer must be one of the loop's observers ({names}), got 'kalman'"
    for call in (
        lambda: loop.response(1j, "kalman"),
        lambda: closed_loop_poles(loop, "kalman"),
        lambda: loop_margins(loop, "kalman"),
    ):
        with pytest.raises(InputError, match=re.escape(message)):
            call()
    with pytest.raises(InputError, match="observer must be an instance of a registered observer"):
        closed_loop_poles(loop, object())


def test_results_have_to_dict_and_plot_on_given_axes(heavy_analysis):
    a = heavy_analysis
    results = [
        a,
        a.responses,
        a.poles["proposed"],
        a.scale["proposed"],
        a.curve,
        a.inertia[0],
        a.inertia[0].limit,
        a.notches[0],
        a.predictions["chen"],
        *a.margins["proposed L"],
    ]
    for r in results:
        json.dumps(r.to_dict(), allow_nan=False)
    fig = Figure()
    axes = fig.subplots(1, 3)
    assert a.margins["proposed L"][2].plot(ax=axes[0]) is fig
    assert a.scale["proposed"].plot(ax=axes[1]) is fig
    assert a.curve.plot(ax=axes[2]) is fig
    assert isinstance(a.margins["proposed L"][2].plot(), Figure)
    assert "UNSTABLE (poles); Nyquist Z = 2 agrees" in axes[0].get_title()
    assert set(a.plot()) >= {"loop_nyquist", "loop_admissible_scale", "loop_bode_error"}
    assert figures.loop_figures is not None


def test_error_map_without_observer_is_computed_once():
    """The figure draws the stored map; the notch depths use the same function of the loop."""
    loop = LinearLoop.from_scenario(PAPER)
    a = loop_analysis(PAPER, omega=[0.5, 2.5, 7.0])
    assert np.array_equal(
        a.responses.computed_torque, loop.computed_torque_error(1j * a.responses.omega)
    )
    w = np.array(PAPER.observer("proposed").internal_model.disturbance.frequencies)
    ct = np.linalg.svd(loop.computed_torque_error(1j * w), compute_uv=False)[:, 0]
    assert [n.computed_torque for n in a.notches[: w.size]] == list(ct)


# ------------------------------------------------------------------ margins and random loops
def random_scenario(rng: np.random.Generator, sigma_range: tuple[float, float]):
    """A plausible scenario: 1-3 frequencies (0 or not), roots of p_alpha real or in lightly to
    well damped pairs, mu, sigma, and heavier or lighter links."""
    freqs = {0.0} if rng.random() < 0.5 else set()
    freqs |= {float(x) for x in np.round(rng.uniform(0.5, 20, rng.integers(1, 4)), 2)}
    nu = sum(1 if w == 0 else 2 for w in freqs)
    roots: list[complex] = []
    while len(roots) < nu:
        if nu - len(roots) >= 2 and rng.random() < 0.4:
            pair = complex(-rng.uniform(0.05, 3), rng.uniform(0.1, 5))
            roots += [pair, pair.conjugate()]
        else:
            roots.append(complex(-rng.uniform(0.3, 3)))
    return load_scenario().replace_observer(
        "proposed",
        frequencies=tuple(sorted(freqs)),
        alpha_poles=tuple(roots),
        sigma=float(10 ** rng.uniform(*np.log10(sigma_range))),
        mu=float(10 ** rng.uniform(0.5, 2.5)),
    )


def test_margins_equal_python_controls_where_its_polynomials_are_exact():
    """For sigma >= 1e-4 python-control's polynomial method on the exact-coefficient transfer
    functions (imdob.loop.transfer) is reliable: every margin and crossover agrees (measured
    <= 3.3e-12 relative over 260 random loops), hence 1e-9. Its one systematic extra, a "phase
    crossover" exactly at an internal-model pole (where its denominator vanishes), is no
    crossing and is left out."""
    import control

    from imdob.loop.transfer import loop_transfer_function

    rng = np.random.default_rng(7)
    scenarios = [PAPER, PAPER.replace_observer("proposed", sigma=0.05)]
    scenarios += [random_scenario(rng, (1e-4, 3e-2)) for _ in range(4)]
    for scenario in scenarios:
        loop = LinearLoop.from_scenario(scenario)
        poles_at = {0.0, *scenario.observer("proposed").internal_model.disturbance.frequencies}
        sigma = loop.observer("proposed").sigma
        for obs in PAPER_OBSERVERS:
            for outer in (False, True):
                for j, m in enumerate(loop_margins(loop, obs, outer=outer)):
                    L = loop_transfer_function(loop, obs, joint=j, outer=outer)
                    gm, pm, sm, wpc, wgc, _ = (
                        np.asarray(x, float)
                        for x in control.stability_margins(L, returnall=True, method="poly")
                    )
                    wpc = wpc / sigma
                    keep = np.isfinite(gm) & (gm > 0)
                    keep &= ~np.isclose(wpc[:, None], list(poles_at), rtol=1e-9).any(axis=1)
                    gm = gm[keep]
                    low = gm[gm < 1].max() if np.any(gm < 1) else 0.0
                    assert m.gain_margin_lower == pytest.approx(low, rel=1e-9)
                    if pm.size:
                        k = np.argmin(np.abs(pm))
                        assert m.phase_margin == pytest.approx(pm[k], rel=1e-9, abs=1e-9)
                        assert m.gain_crossover == pytest.approx(wgc[k] / sigma, rel=1e-9)
                    if sm.size:
                        assert m.stability_margin == pytest.approx(sm.min(), rel=1e-9)


def test_random_loops_nyquist_agrees_with_the_poles():
    """Seeded random loops, sigma from 1e-10 to 0.3: no row fails, every Nyquist count agrees
    with the poles (P > 0 included), and where double precision is reliable (sigma >= 1e-3) the
    poles equal the eta-coordinate matrix's (measured <= 1e-10; 1e-7 allowed)."""
    rng = np.random.default_rng(11)
    for _ in range(12):
        scenario = random_scenario(rng, (1e-10, 0.3))
        loop = LinearLoop.from_scenario(scenario)
        for lp in (loop.joint(0), loop):
            for obs in PAPER_OBSERVERS:
                for outer in (False, True):
                    for m in loop_margins(lp, obs, outer=outer):
                        assert m.nyquist_agrees, (
                            scenario.observer("proposed").sigma,
                            obs,
                            outer,
                            m.label,
                            m.notes,
                        )
        if scenario.observer("proposed").sigma >= 1e-3:
            poles = closed_loop_poles(loop).poles
            assert matched(poles, np.linalg.eigvals(eta_matrix(loop))) < 1e-7
