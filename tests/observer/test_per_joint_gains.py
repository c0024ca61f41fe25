"""Per-joint observer gains ``Lambda = M-bar^-1 K``, ``K = diag(mu_1, ..., mu_n)`` (issue 19).

The references are independent of the code under test: the fast subsystem is written here from
the derivation of docs/theory.md section 14 (``sigma w' = -(M^-1 + M-bar^-1) K w + M^-1 (I ⊗
C_nu) eta``, ``sigma eta' = (I ⊗ A_nu) eta - (I ⊗ alpha^fl) K w`` in ``w = (q' - zeta) /
sigma``), the closed loop is the observer's own state-space model closed by hand, and the
float fast path of the paper arm is compared with the generic NumPy path.
"""

from __future__ import annotations

import numpy as np
import pytest

from imdob.digital.simulate import simulate_digital
from imdob.errors import InputError
from imdob.loop.linear import LinearLoop
from imdob.loop.poles import closed_loop_matrix
from imdob.observer import InternalModelObserver
from imdob.observer.fast_matrix import A_psi, scaled_pairs
from imdob.observer.filter import InternalModel
from imdob.scenario.digital import DigitalSettings
from imdob.scenario.model import load_scenario

GAINS = (50.0, 12.0)


def _fast_reference(M: np.ndarray, M_bar: np.ndarray, alpha, K) -> np.ndarray:
    """The fast subsystem in ``(w, eta)`` from the derivation, built without ``A_psi``."""
    n, nu = len(K), len(alpha)
    K = np.diag(K)
    A_nu = np.eye(nu, k=1)
    C = np.eye(nu)[:1]
    a_fl = np.array(alpha[::-1], dtype=float).reshape(nu, 1)
    M_inv, Mb_inv = np.linalg.inv(M), np.linalg.inv(M_bar)
    top = np.hstack([-(M_inv + Mb_inv) @ K, M_inv @ np.kron(np.eye(n), C)])
    bottom = np.hstack([-np.kron(np.eye(n), a_fl) @ K, np.kron(np.eye(n), A_nu)])
    return np.vstack([top, bottom])


def _paper_loop(mu) -> LinearLoop:
    scenario = load_scenario()
    loop = LinearLoop.from_scenario(scenario)
    return loop.with_observer(loop.observer("proposed").replace(mu=mu))


def test_a_psi_is_the_derived_fast_subsystem() -> None:
    loop = _paper_loop(GAINS)
    alpha = loop.observer("proposed").internal_model.alpha
    ours = np.sort_complex(np.linalg.eigvals(A_psi(loop.M, loop.M_bar, alpha, GAINS)))
    ref = np.sort_complex(np.linalg.eigvals(_fast_reference(loop.M, loop.M_bar, alpha, GAINS)))
    # the same spectrum (the two differ by the sign of the zeta state); eigenvalues of
    # 16 x 16 matrices with entries up to 1e2 agree to ~1e-12 relative
    np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-9)


def test_the_scaled_scalar_problem_is_similar() -> None:
    """``A_psi`` with per-joint gains has the spectrum of the scalar problem on the pairs
    ``D^-1 M D^-1`` (so the scalar P_psi search covers it)."""
    loop = _paper_loop(GAINS)
    alpha = loop.observer("proposed").internal_model.alpha
    Ms, Mbs, mu0 = scaled_pairs(loop.M, loop.M_bar, GAINS)
    assert mu0 == max(GAINS)
    left = np.sort_complex(np.linalg.eigvals(A_psi(loop.M, loop.M_bar, alpha, GAINS)))
    right = np.sort_complex(np.linalg.eigvals(A_psi(Ms, Mbs, alpha, mu0)))
    np.testing.assert_allclose(left, right, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("sigma", [1e-3, 1e-4])
def test_singular_perturbation_limit_of_the_closed_loop_poles(sigma: float) -> None:
    """As sigma -> 0 the fast closed-loop poles, times sigma, tend to eig(A_psi) with K: the
    distance shrinks like sigma (first-order perturbation of the fast block)."""
    loop = _paper_loop(GAINS)
    obs = loop.observer("proposed").replace(sigma=sigma)
    loop = loop.with_observer(obs)
    alpha = obs.internal_model.alpha
    n = loop.n
    A = closed_loop_matrix(loop, obs, time_scale=sigma)  # poles in p = sigma s
    p = np.linalg.eigvals(A)
    fast = p[np.argsort(-np.abs(p))][: n * (1 + obs.internal_model.nu)]
    ref = np.linalg.eigvals(_fast_reference(loop.M, loop.M_bar, alpha, GAINS))
    worst = max(np.min(np.abs(fast - r)) for r in ref)
    # the slow-fast coupling moves each fast pole by O(sigma) (measured 5.29 sigma at sigma =
    # 1e-2, 1e-3 and 1e-4: first order); 10 sigma fails if the limit is not A_psi with K
    assert worst < 10 * sigma


def test_equal_gains_give_the_scalar_numbers_bit_for_bit() -> None:
    im = InternalModel.design([0, 2, 3, 5], sigma=0.2)
    scalar, vector = InternalModelObserver(50.0, im), InternalModelObserver((50.0, 50.0), im)
    loop = _paper_loop(50.0)
    a, b = scalar.linear_system(loop), vector.linear_system(loop)
    for name in ("A", "B", "C", "D"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    ea, eb = scalar.error_form(2, 45.0, 10.0), vector.error_form(2, 45.0, 10.0)
    assert np.array_equal(ea.T, eb.T) and np.array_equal(ea.A, eb.A)
    assert np.array_equal(
        A_psi(loop.M, loop.M_bar, im.alpha, 50.0), A_psi(loop.M, loop.M_bar, im.alpha, [50, 50])
    )


def test_sampled_data_fast_path_agrees_with_the_generic_path_for_per_joint_gains() -> None:
    scenario = load_scenario().replace_observer("proposed", mu=GAINS, sigma=0.2)
    settings = DigitalSettings(sample_period=1e-3, delay=1)
    fast = simulate_digital(scenario, settings, "proposed", t_final=2.0)
    generic = simulate_digital(scenario, settings, "proposed", t_final=2.0, generic=True)
    assert fast.success and generic.success
    # the same difference equations on floats and on NumPy arrays: rounding only
    np.testing.assert_allclose(fast.q, generic.q, rtol=0, atol=1e-11)


def test_per_joint_gains_change_the_loop() -> None:
    """The light joint's slower filter moves the closed-loop poles: the vector is used."""
    one = np.linalg.eigvals(closed_loop_matrix(_paper_loop(50.0)))
    two = np.linalg.eigvals(closed_loop_matrix(_paper_loop(GAINS)))
    assert np.max(np.abs(np.sort_complex(one) - np.sort_complex(two))) > 1.0


def test_scenario_reads_per_joint_mu_and_refuses_the_wrong_length(tmp_path) -> None:
    path = tmp_path / "gains.toml"
    path.write_text("[observer.internal_model]\nmu = [50, 12]\n")
    scenario = load_scenario(path)
    assert scenario.observer("proposed").mu == GAINS
    path.write_text("[observer.internal_model]\nmu = [50, 12, 3]\n")
    with pytest.raises(InputError, match=r"observer.internal_model.mu must .*one entry per joint"):
        load_scenario(path)
    path.write_text("[observer.internal_model]\nmu = [50, -1]\n")
    with pytest.raises(InputError, match=r"observer.internal_model.mu\[1\] must be > 0"):
        load_scenario(path)


def test_the_robust_sets_of_per_joint_gains_are_the_scaled_pairs() -> None:
    """``build_set`` scales the pairs; its Hurwitz verdict equals the direct ``A_psi`` with
    ``K`` on the unscaled pairs (a second route), and the one-joint ratio set is refused."""
    from imdob.robust.analysis import hurwitz_scan
    from imdob.robust.sets import alpha_and_mu, build_set

    scalar = load_scenario()
    scenario = scalar.replace_observer("proposed", mu=GAINS)
    plain = build_set("configuration", scalar, 16)
    scaled = build_set("configuration", scenario, 16)
    alpha, mu0 = alpha_and_mu(scenario, None, None)
    assert mu0 == max(GAINS)
    direct = np.linalg.eigvals(A_psi(plain.M, plain.M_bar, alpha, GAINS)).real.max(axis=1)
    scan = hurwitz_scan(scaled, alpha, mu0)
    # the same spectra (similar matrices): max Re agrees to rounding on O(1..100) entries
    np.testing.assert_allclose(scan.max_real, direct, rtol=1e-8, atol=1e-9)
    assert scan.hurwitz == bool(direct.max() < 0)
    with pytest.raises(InputError, match="the 'ratio' set has n = 1 and one mu"):
        build_set("ratio", scenario, 8)
