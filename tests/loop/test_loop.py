"""The linearised loop (issue 5): structure, numerics, margins, fast loop and inertia ratio.

Each check is traced to the paper (docs/theory.md: Fig. 1, eq. 4, 11, 14) or to an independent
computation: python-control interconnections, 60-digit mpmath evaluation of realization (11),
eigenvalues of A_psi, a linear time-domain simulation.
"""

from __future__ import annotations

import itertools
import json

import control
import mpmath as mp
import numpy as np
import pytest
from matplotlib.figure import Figure
from scipy.optimize import brentq, linear_sum_assignment

import imdob.loop.analysis
import imdob.loop.blocks
import imdob.loop.fast
import imdob.loop.linear
import imdob.loop.margins
import imdob.loop.poles
import imdob.loop.predict
import imdob.loop.time_response
import imdob.loop.transfer
from imdob.cli.common import to_jsonable
from imdob.errors import InputError
from imdob.loop.analysis import loop_analysis
from imdob.loop.blocks import closed_loop_system, loop_at_input_system, loop_blocks
from imdob.loop.fast import FastLoop, inertia_ratio_limit
from imdob.loop.linear import LinearLoop, validate_configuration, validate_omega
from imdob.loop.margins import loop_margins
from imdob.loop.predict import predict_steady_state
from imdob.loop.time_response import linear_time_response
from imdob.loop.transfer import loop_transfer_function
from imdob.observer import ChenObserver, InternalModelObserver
from imdob.observer.fast_matrix import A_psi
from imdob.scenario.model import Signal, Sinusoid, load_scenario

PAPER = load_scenario()
BINOMIAL = (1.0, 7.0, 21.0, 35.0, 35.0, 21.0, 7.0)  # p_alpha = (p + 1)^7


def a_psi(M, M_bar, mu, alpha):
    """eq. (14) with the argument order these tests were written in."""
    return A_psi(M, M_bar, alpha, mu)


def arm(sigma: float = 1e-3) -> LinearLoop:
    return LinearLoop.from_scenario(PAPER.replace_observer("proposed", sigma=sigma))


def proposed(loop: LinearLoop) -> InternalModelObserver:
    """The loop's internal-model observer (its mu, sigma, Q_chi)."""
    return loop.observer("proposed")


def paper_observers(sigma: float = 1e-3) -> tuple[InternalModelObserver, ChenObserver]:
    """The paper's two observers (mu = 50, c = 1000) at ``sigma``."""
    im = PAPER.observer("proposed").internal_model
    return (InternalModelObserver(50.0, im).replace(sigma=sigma), ChenObserver(1000.0))


def rel(a, b) -> float:
    a, b = np.asarray(a, dtype=complex), np.asarray(b, dtype=complex)
    return float(np.max(np.abs(a - b) / np.abs(b)))


# ------------------------------------------------------------------ structure (Fig. 1)
@pytest.mark.parametrize("observer", ["proposed", "chen"])
@pytest.mark.parametrize("which", ["coupled", "joint 1", "joint 2"])
def test_structured_maps_equal_the_interconnection(observer, which):
    """At sigma = 0.1 (well conditioned) the factored maps equal control.interconnect's.

    The reference is python-control's frequency response of the interconnected realization (up
    to 20 states, a complex solve per point): measured relative differences <= 1.5e-10, so 1e-9;
    the e/qd sum cancels and is compared relative to its largest term (measured <= 5e-12)."""
    loop = arm(0.1)
    if which != "coupled":
        loop = loop.joint(int(which[-1]) - 1)
    n = loop.n
    w = np.logspace(-1, 3, 13)
    r = loop.response(1j * w, observer)
    H = np.moveaxis(
        closed_loop_system(loop, observer)(1j * w, squeeze=False), -1, 0
    )  # (N, out, in)
    e, tau = slice(0, n), slice(n, 2 * n)
    qd, dqd, ddqd, td = (slice(k * n, (k + 1) * n) for k in range(4))
    jw = (1j * w)[:, None, None]
    assert rel(H[:, e, td], r["e/tau_d"]) < 1e-9
    assert np.max(np.abs(H[:, tau, td] - r["tau/tau_d"])) < 1e-9
    terms = (H[:, e, qd], jw * H[:, e, dqd], jw**2 * H[:, e, ddqd])
    # the sum cancels: compare at its own accuracy (relative to the largest term)
    scale = np.max(sum(np.abs(x) for x in terms), axis=(1, 2), keepdims=True)
    assert np.all(np.abs(sum(terms) - r["e/qd"]) <= 1e-10 * scale)
    for outer, name in ((False, "L"), (True, "L_full")):
        L = np.moveaxis(
            loop_at_input_system(loop, observer, outer=outer)(1j * w, squeeze=False), -1, 0
        )
        assert rel(L, r[name]) < 1e-9


def test_loop_is_c_times_inertia_ratio_times_zeta_filter():
    """The claim L = C (m-bar / m) F, with F = 1 / (1 + sigma m-bar s / mu) the zeta filter."""
    loop = arm(0.1).joint(0)  # (at small sigma the float realization cannot resolve C)
    m, mb = loop.M[0, 0], loop.M_bar[0, 0]
    obs = proposed(loop)
    im = obs.internal_model
    s = 1j * np.logspace(0, 4, 17)
    F = 1.0 / (1.0 + obs.sigma * mb * s / obs.mu)
    expected = F * mb / m / im.one_minus_q(s)
    L = loop_at_input_system(loop, "proposed")(s).ravel()  # from the named blocks
    assert rel(L, expected) < 1e-9
    # from q' alone d-hat = tau_p-hat = M-bar zeta' = m-bar s F(s) q': the observer block
    block = next(b for b in loop_blocks(loop, "proposed") if b.name == "observer")
    assert block.input_labels == ["dq[0]", "tau[0]"] and block.output_labels == ["d_hat[0]"]
    assert rel(block(s, squeeze=False)[0, 0], mb * s * F) < 1e-12
    # and from tau: -Q_chi (the internal-model filter), d-hat = tau_p-hat - Q_chi tau
    assert rel(block(s, squeeze=False)[0, 1], -im.q(s)) < 1e-9
    assert rel(loop.response(s)["F"][:, 0, 0], F) < 1e-14


def test_internal_model_zeros_of_the_interconnection():
    """Independent of the factored form: the transmission zeros of e/tau_d (sigma = 0.1)."""
    loop = arm(0.1).joint(0)
    zeros = closed_loop_system(loop, "proposed")[0, 3].zeros()
    for r in proposed(loop).internal_model.disturbance.expected_poles:
        assert np.min(np.abs(zeros - r)) < 1e-7
    zeros_chen = closed_loop_system(loop, "chen")[0, 3].zeros()
    assert np.min(np.abs(zeros_chen)) < 1e-9  # Chen: integral action only
    assert np.min(np.abs(zeros_chen - 2j)) > 0.1


# ------------------------------------------------------------------ numerics
def _mp_one_minus_q(im, s: complex) -> mp.mpc:
    """1 - Q_chi(s) from realization (11) in 60-digit arithmetic (no factored formula)."""
    with mp.workdps(60):
        nu, sig = im.nu, mp.mpf(im.sigma)
        a_fl = [mp.mpf(a) for a in im.alpha_fl]
        d_fl = [mp.mpf(d) for d in im.disturbance.delta_fl]
        A, B = mp.matrix(nu, nu), mp.matrix(nu, 1)
        for i in range(nu):
            if i + 1 < nu:
                A[i, i + 1] = 1
            A[i, 0] -= a_fl[i] / sig ** (i + 1)
            B[i, 0] = a_fl[i] / sig ** (i + 1) - d_fl[i]
        x = mp.lu_solve(mp.mpc(s) * mp.eye(nu) - A, B)
        return 1 - x[0]


def _mp_error_map(loop: LinearLoop, s: complex) -> mp.mpc:
    """e/tau_d of the SISO loop solved from its equations in 60 digits."""
    with mp.workdps(60):
        z = mp.mpc(s)
        m, mb = mp.mpf(loop.M[0, 0]), mp.mpf(loop.M_bar[0, 0])
        obs = proposed(loop)
        a = mp.mpf(obs.mu) / mp.mpf(obs.sigma) / mb
        one = _mp_one_minus_q(obs.internal_model, s)
        den = one * m * z**2 + mb * (loop.kd * z + loop.kp) + mb * a / (z + a) * z**2
        return -one / den


@pytest.mark.parametrize("w", [0.5, 1.0, 4.0, 10.0])
def test_structured_evaluation_holds_where_the_naive_path_fails(w):
    """sigma = 1e-3: |1 - Q| ~ 1e-19. Float difference and 20-state realization: roundoff."""
    loop = arm(1e-3).joint(0)
    im, s = proposed(loop).internal_model, 1j * w
    ref = complex(_mp_one_minus_q(im, s))
    ref_e = complex(_mp_error_map(loop, s))
    assert abs(ref) < 1e-14
    assert rel(im.one_minus_q(s), ref) < 1e-12
    assert rel(loop.response(s)["e/tau_d"][0, 0, 0], ref_e) < 1e-12
    naive = 1.0 - im.q(s)  # 1 - Q as a floating-point difference
    naive_e = closed_loop_system(loop, "proposed")(s)[0, 3]  # the interconnected state space
    assert rel(naive, ref) > 1e-2
    if w <= 4.0:
        assert rel(naive_e, ref_e) > 1e-2


def test_exact_zeros_on_the_imaginary_axis():
    loop = arm(1e-3)
    w = np.array(proposed(loop).internal_model.disturbance.frequencies)
    g = loop.response(1j * w, "proposed")["e/tau_d"]
    assert np.all(g == 0.0)
    c = loop.response(1j * w, "chen")["e/tau_d"]
    assert np.all(c[0] == 0.0)  # Chen rejects constants (integral action) ...
    sv = np.linalg.svd(c[1:], compute_uv=False)[:, 0]
    assert np.all(sv > 1e-5)  # ... but not the sinusoids
    near = loop.response(1j * w[1:] * (1 + 1e-6), "proposed")["e/tau_d"]
    assert np.all(np.abs(near) > 0)  # a notch, not a dead zero band


# ------------------------------------------------------------------ transfer functions, margins
@pytest.mark.parametrize("observer", ["proposed", "chen"])
@pytest.mark.parametrize("outer", [False, True])
@pytest.mark.parametrize("sigma", [0.1, 1e-3])
def test_transfer_functions_equal_the_interconnection(observer, outer, sigma):
    """The polynomial L(p) (loop-at-a-time) against the cut interconnection in p = sigma s.

    Measured: <= 2.8e-10 against the interconnection (state-space evaluation, as above), hence
    1e-7; <= 4e-14 against the loop-at-a-time formula from the factored maps, hence 1e-10."""
    loop = arm(sigma)
    # at sigma = 1e-3 the float realization cannot resolve 1 - Q below p ~ 1e-2 (see above)
    p = np.logspace(-3 if sigma > 0.01 else -1, 2, 11)
    for j in range(2):
        tf = loop_transfer_function(loop, observer, joint=j, outer=outer)
        ic = loop_at_input_system(loop, observer, broken=[j], outer=outer, time_scale=sigma)
        assert rel(ic(1j * p).ravel(), tf(1j * p)) < 1e-7
        r = loop.response(1j * p / sigma, observer)["L_full" if outer else "L"]
        k = 1 - j
        Lj = r[:, j, j] - r[:, j, k] * r[:, k, j] / (1 + r[:, k, k])
        assert rel(Lj, tf(1j * p)) < 1e-10


def test_margins_of_the_paper_loops():
    loop = arm(1e-3)
    found = loop_margins(loop) + loop_margins(loop.joint(0)) + loop_margins(loop.joint(1))
    for m in found:
        assert m.stable and m.closed_loop_rhp_poles == 0 and not m.notes
        assert 0.3 < m.gain_margin_lower < 0.7 and np.isinf(m.gain_margin_upper)
        assert 80 < m.phase_margin < 130
        assert 1e3 < m.gain_crossover < 2e4  # rad/s, ~ 1 / sigma
    chen = loop_margins(loop, "chen", outer=True)
    assert all(m.stable and m.phase_margin > 90 for m in chen)


@pytest.mark.parametrize("sigma", [1e-6, 1e-8])
def test_margins_hold_for_small_sigma(sigma):
    """In p = sigma s the loop hardly changes with sigma, so neither may its verdict; the
    internal-model poles +-j sigma w_k are then far closer together than any fixed detour
    radius (python-control's 1e-4 used to enclose several of them and count the loop unstable):
    the contour's detours scale with the gaps (the full sweep is in test_loop_verdicts)."""
    (ref,) = loop_margins(arm(1e-3).joint(0))
    (m,) = loop_margins(arm(sigma).joint(0))
    assert m.stable and m.closed_loop_rhp_poles == 0 and not m.notes
    # the margin moves by O(sigma) towards its sigma -> 0 limit (measured 1.2e-5 relative)
    assert m.gain_margin_lower == pytest.approx(ref.gain_margin_lower, rel=1e-3)


def test_unstable_loop_is_reported_unstable():
    loop = LinearLoop.siso(3.0, 1.0, kp=45, kd=10, observers=paper_observers())
    (m,) = loop_margins(loop)
    assert not m.stable and m.closed_loop_rhp_poles > 0 and m.gain_margin > 1
    assert np.max(closed_loop_system(loop, time_scale=1e-3).poles().real) > 0


# ------------------------------------------------------------------ fast loop, eq. (14)
def test_a_psi_matches_the_paper_formula_and_fast_interconnection():
    loop = arm(1e-3)
    for lp in (loop, loop.joint(0), loop.joint(1)):
        fast = FastLoop.from_loop(lp, proposed(lp))
        ref = np.linalg.eigvals(fast.a_psi())
        poles = fast.closed_loop().poles()
        r, c = linear_sum_assignment(np.abs(poles[:, None] - ref[None, :]))
        assert np.max(np.abs(poles[r] - ref[c])) < 1e-9
    # n = 1, nu = 1 by hand: [[0, mu a1], [-1/m, -mu (1/m + 1/mb)]]
    assert np.allclose(a_psi([[2.0]], [[4.0]], 3.0, [5.0]), [[0, 15], [-0.5, -2.25]])
    ratios = np.array([0.3, 1.0, 2.5])
    stacked = imdob.loop.fast._a_psi_siso(ratios, 13.0, BINOMIAL)
    for k, r in enumerate(ratios):
        assert np.array_equal(stacked[k], a_psi([[r]], [[1.0]], 13.0, BINOMIAL))


def _phase_crossings(a: float, alpha) -> list[tuple[float, float]]:
    """(r, w) with 1 + G(j w) / r = 0, G(p) = p_alpha(p) / (p^nu (1 + p / a)), sorted by r.

    A third way, written here from the fast loop's characteristic polynomial p^nu (1 + p / a)
    + p_alpha(p) / r (n = 1, m_bar = 1, m = r, a = mu / m_bar): scan Im G(j w) for sign changes
    on a fine log grid, refine each with Brent to 1e-15 relative, keep those with Re G < 0.
    """
    p_alpha = np.concatenate(([1.0], np.asarray(alpha, float)[::-1]))

    def G(w):
        p = 1j * w
        return np.polyval(p_alpha, p) / (p ** len(alpha) * (1 + p / a))

    grid = np.geomspace(1e-3, 1e5, 40001)
    im = G(grid).imag
    changes = np.flatnonzero(np.sign(im[:-1]) != np.sign(im[1:]))
    w = [
        brentq(lambda x: G(x).imag, grid[k], grid[k + 1], xtol=1e-300, rtol=1e-15) for k in changes
    ]
    return sorted((float(-G(x).real), float(x)) for x in w if G(x).real < 0)


@pytest.mark.parametrize(
    ("mu_over_m_bar", "alpha"),
    [
        (5.0, BINOMIAL),
        (50 / 3.852291554575202, BINOMIAL),
        (76.19, BINOMIAL),
        (1000.0, BINOMIAL),
        (20.0, tuple(imdob.observer.filter.alpha_from_poles([-2, -1 + 1j, -1 - 1j]))),
    ],
)
def test_inertia_ratio_limit_two_ways(mu_over_m_bar, alpha):
    """Nyquist gain margin of L_fast and bisection on max Re eig(A_psi) agree to 1e-6, and both
    equal a third, in-test computation (``_phase_crossings``): the smallest r where the fast
    loop's characteristic polynomial has a root j w. Measured agreement of all three <= 1.1e-14
    relative (Brent to 1e-15 on a smooth G, the library's xtol 1e-14); 1e-10 leaves margin."""
    r = inertia_ratio_limit(mu_over_m_bar, alpha)
    assert r.relative_agreement < 1e-6
    crossings = _phase_crossings(mu_over_m_bar, alpha)
    limit, crossover = crossings[0]
    assert r.limit == pytest.approx(limit, rel=1e-10)
    assert r.limit_eig == pytest.approx(limit, rel=1e-10)
    assert r.crossover == pytest.approx(crossover, rel=1e-10)
    # critical gains of L_fast at m = m_bar are 1 / r at every crossing
    assert r.critical_gains == pytest.approx(sorted(1 / x for x, _ in crossings), rel=1e-9)
    assert r.margins is not None and r.margins.stable == (r.limit > 1)
    below = np.linalg.eigvals(a_psi([[r.limit * (1 - 1e-6)]], [[1.0]], mu_over_m_bar, alpha))
    above = np.linalg.eigvals(a_psi([[r.limit * (1 + 1e-6)]], [[1.0]], mu_over_m_bar, alpha))
    assert below.real.max() < 0 < above.real.max()
    # at the limit the fast loop has a pole on the imaginary axis at the crossover
    at = np.linalg.eigvals(a_psi([[r.limit]], [[1.0]], mu_over_m_bar, alpha))
    assert np.min(np.abs(at - 1j * r.crossover)) < 1e-6


def test_inertia_ratio_limit_is_the_exact_loops_margin_as_sigma_vanishes():
    """The finite-sigma margin of the SISO loop tends to the fast-loop limit."""
    m_bar, ratio = 3.85, 0.9
    limit = inertia_ratio_limit(50 / m_bar, BINOMIAL).limit
    errors = []
    for sigma in (1e-2, 1e-3, 1e-4):
        loop = LinearLoop.siso(ratio * m_bar, m_bar, kp=45, kd=10, observers=paper_observers(sigma))
        (m,) = loop_margins(loop, outer=True)
        errors.append(abs(ratio / m.gain_margin_lower - limit) / limit)
    assert errors[0] > errors[1] > errors[2] and errors[2] < 1e-3


@pytest.mark.parametrize("which", ["joint 1", "coupled"])
def test_sigma_times_fast_poles_converge_to_eig_a_psi(which):
    """sigma lambda_fast(sigma) -> eig(A_psi), first order in sigma (sigma = 1e-2 .. 1e-4)."""
    errors = []
    for sigma in (1e-2, 1e-3, 1e-4):
        loop = arm(sigma)
        loop = loop.joint(0) if which == "joint 1" else loop
        errors.append(imdob.loop.analysis.fast_pole_error(loop))
    assert errors[2] < 1e-3
    for a, b in itertools.pairwise(errors):
        assert 7 < a / b < 13  # O(sigma)


# ------------------------------------------------------------------ predictions
def test_predicted_amplitude_is_gain_times_amplitude():
    loop = arm(1e-3).joint(0)
    d = [Signal(0.0, (Sinusoid(5.0, 2.0, np.pi / 5),))]
    for obs in ("proposed", "chen"):
        p = predict_steady_state(loop, obs, d)
        g = abs(loop.response(np.array([2j]), obs)["e/tau_d"][0, 0, 0])
        assert p.components[0]["amplitude"][0] == pytest.approx(5.0 * g, rel=1e-12)
        assert p.peak[0] == pytest.approx(5.0 * g, rel=1e-3)
    assert predict_steady_state(loop, "proposed", d).peak[0] == 0.0


def test_prediction_matches_a_linear_simulation():
    """Chen's loop (well conditioned) simulated with control.forced_response: same steady state."""
    loop = arm(1e-3)
    d = PAPER.disturbance
    p = predict_steady_state(loop, "chen", d, window=(6.0, 10.0), samples=4001)
    t = np.linspace(0.0, 10.0, 10001)
    u = np.zeros((8, t.size))
    u[6], u[7] = d[0].derivative(t), d[1].derivative(t)
    y = control.forced_response(closed_loop_system(loop, "chen"), t, u).outputs[:2]
    late = t >= 6.0
    peak = np.max(np.abs(y[:, late]), axis=1)
    assert np.allclose(peak, p.peak, rtol=2e-3)


def test_linear_time_response_agrees_with_the_frequency_prediction():
    """Chen: the simulated steady state matches |e/tau_d| x amplitude (plus the small N part)."""
    r = linear_time_response(PAPER, "chen")
    p = predict_steady_state(arm(1e-3), "chen", PAPER.disturbance, PAPER.reference)
    assert np.allclose(r.ss_max_error, p.peak_with_reference, rtol=0.02)
    assert r.to_dict()["samples"] == PAPER.samples


def test_linear_time_response_residual_is_first_order_in_sigma():
    """Proposed: q - q-bar comes from the zeta filter's lag, O(sigma) (cf. Fig. 6)."""
    rms = [
        linear_time_response(
            PAPER.replace_observer("proposed", sigma=s), "proposed"
        ).rms_diff_nominal
        for s in (1e-2, 1e-3)
    ]
    ratio = rms[0] / rms[1]
    assert 7 < ratio[0] < 14  # joint 1 (Fig. 6's joint): first order
    assert ratio[1] > 7  # joint 2: at sigma = 1e-2 higher-order terms still add
    assert np.all(rms[1] < 1e-5)


# ------------------------------------------------------------------ inputs
def test_bad_inputs():
    with pytest.raises(InputError, match="configuration must have length 2"):
        validate_configuration([1.0], 2)
    with pytest.raises(InputError, match="non-empty"):
        validate_omega([])
    with pytest.raises(InputError, match="strictly increasing"):
        validate_omega([1.0, 1.0])
    with pytest.raises(InputError, match="> 0"):
        validate_omega([0.0, 1.0])
    with pytest.raises(InputError, match="finite"):
        validate_omega([1.0, np.inf])
    with pytest.raises(InputError, match="symmetric positive definite"):
        LinearLoop([[1.0, 2.0], [2.0, 1.0]], np.eye(2), 1, 1, paper_observers())
    with pytest.raises(InputError, match="m must be > 0"):
        LinearLoop.siso(-1, 1, kp=1, kd=1, observers=paper_observers())
    with pytest.raises(InputError, match="configuration must have length 2"):
        loop_analysis(PAPER, [0.1, 0.2, 0.3])
    with pytest.raises(InputError, match="omega must be strictly increasing"):
        loop_analysis(PAPER, omega=[3.0, 2.0])
    with pytest.raises(InputError, match="joint must be 1 or 2"):
        loop_transfer_function(arm(), joint=None)


# ------------------------------------------------------------------ the analysis object
@pytest.fixture(scope="module")
def analysis():
    return loop_analysis(PAPER)


def test_loop_analysis_summary(analysis):
    d = to_jsonable(analysis.to_dict())
    json.dumps(d, allow_nan=False)
    assert d["mode"] == "coupled" and d["configuration"] == pytest.approx([0.0, np.pi / 12])
    assert 0.3 < d["gain_margin"] < 0.7 and 80 < d["phase_margin"] < 130
    assert d["inertia_ratio_agreement"] < 1e-6
    assert 1.5 < d["inertia_ratio_limit"] < 2.1
    prop = [n for n in d["notch_depths"] if n["observer"] == "proposed"]
    chen = [n for n in d["notch_depths"] if n["observer"] == "chen"]
    assert all(n["exact_zero"] for n in prop)
    assert [n["exact_zero"] for n in chen] == [True, False, False, False]
    pred = d["predicted_steady_state_error"]
    assert max(pred["proposed"]["peak"]) == 0.0
    assert all(1e-4 < x < 1e-3 for x in pred["chen"]["peak"])  # Fig. 7: ~5e-4 rad for Chen
    assert all(d["closed_loop_stable"].values())
    assert d["fast_pole_error"] < 0.01


def test_systems_are_control_objects(analysis):
    systems = analysis.systems()
    assert isinstance(systems["closed_loop proposed"], control.StateSpace)
    assert isinstance(systems["L(p) chen loop 2 at a time"], control.TransferFunction)
    assert systems["closed_loop proposed"].nstates == 2 * 2 + 2 + 2 * 7


def test_plots_are_figures(analysis):
    figs = analysis.plot()
    assert set(figs) >= {"loop_bode_q", "loop_bode_error", "loop_nyquist", "loop_inertia_ratio"}
    assert all(isinstance(f, Figure) for f in figs.values())
    frd = analysis.responses.frd("proposed", "e/tau_d")
    assert isinstance(frd, control.FrequencyResponseData) and frd.ninputs == 2
    assert analysis.responses.singular_values("chen", "S_full").shape[1] == 2


def test_siso_analysis_keeps_the_scenarios_inertia_error():
    a = loop_analysis(PAPER, m_bar=2.0, joint=2)
    ratio = a.joint_loops[0].M[0, 0] / 2.0
    coupled = LinearLoop.from_scenario(PAPER)
    assert ratio == pytest.approx(coupled.M[1, 1] / coupled.M_bar[1, 1])
    assert a.mode == "siso" and len(a.inertia) == 1 and a.inertia[0].joint == 1
    assert all(isinstance(f, Figure) for f in a.plot().values())
    json.dumps(a.to_dict(), allow_nan=False)  # plain JSON types already
