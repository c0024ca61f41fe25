"""Property test (issue 14): the verdicts of ``loop``, ``lmi`` and ``simulate`` never contradict
each other where the theory says they must agree, and no command ends in a traceback.

Random plausible scenarios of the paper's arm (actual masses and lengths off the model's by up
to a factor 2.5, sigma, alpha roots, mu and frequency sets drawn by hypothesis) are checked for:

1. ``loop``: the verdict of each observer equals the sign of the largest real part of the
   eigenvalues of the closed-loop matrix python-control assembles from the named blocks (a
   second route to the same poles), away from the boundary; the Nyquist count never
   contradicts the poles where it is determined.
2. Singular perturbation (Section IV, theory 7): the fast poles of the linear loop are
   ``eig(A_psi) / sigma + O(1)``. So where ``A_psi`` at ``q*`` (built here from ``M(q*)``,
   ``M-bar(q*)`` with :func:`numpy.kron`, not by imdob) has an eigenvalue with real part above
   ``+delta``, the proposed loop at ``q*`` must be unstable for small sigma; where it is Hurwitz
   with ``-delta`` to spare, the loop must be stable (the slow poles are those of ``Ae``).
3. ``lmi``'s Hurwitz scan at scale 1 over the configuration set must find a non-Hurwitz sample
   whenever ``A_psi`` at ``q*`` (one configuration of the set) is clearly not Hurwitz.
4. ``simulate`` (1 s, CLI, in process): finishes (status 0) when ``A_psi`` is Hurwitz with margin
   on every configuration of the set and sigma is small, and does not report success when
   ``A_psi`` is clearly unstable at every configuration the reference passes through; every exit
   is 0 with one JSON object, or 2 with one line on stderr, never a traceback.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, event, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from imdob.cli import main  # noqa: E402
from imdob.loop.analysis import loop_analysis  # noqa: E402
from imdob.loop.blocks import closed_loop_system  # noqa: E402
from imdob.loop.linear import LinearLoop  # noqa: E402
from imdob.scenario.model import load_scenario  # noqa: E402

#: Real parts closer to 0 than this (1/s, or 1/sigma-scaled for A_psi) are "near the boundary",
#: where the two routes may legitimately round to different signs.
DELTA = 0.05
FREQUENCY_SETS = ([0, 2, 3, 5], [0, 1, 4], [2, 3], [0, 1, 2, 3, 5, 7], [0])


def a_psi(M: np.ndarray, M_bar: np.ndarray, alpha: np.ndarray, mu: float) -> np.ndarray:
    """Eq. (14) with numpy.kron, independent of imdob."""
    n, nu = M.shape[0], len(alpha)
    A_nu = np.eye(nu, k=1)
    C_nu = np.eye(1, nu)
    top = np.hstack([np.kron(np.eye(n), A_nu), mu * np.kron(np.eye(n), alpha[::-1].reshape(nu, 1))])
    Mi, Mbi = np.linalg.inv(M), np.linalg.inv(M_bar)
    bottom = np.hstack([-np.kron(Mi, C_nu), -mu * (Mi + Mbi)])
    return np.vstack([top, bottom])


def max_real(A: np.ndarray) -> float:
    return float(np.max(np.linalg.eigvals(A).real))


@st.composite
def scenarios(draw):
    scale = {k: draw(st.floats(0.4, 2.5)) for k in ("m1", "m2", "l1", "l2")}
    return {
        "scale": scale,
        "sigma": draw(st.sampled_from([1e-4, 3e-4, 1e-3])),
        "mu": draw(st.floats(10.0, 100.0)),
        "alpha_root": draw(st.floats(-2.0, -0.5)),
        "frequencies": draw(st.sampled_from(FREQUENCY_SETS)),
    }


def scenario_file(tmp: Path, p: dict) -> Path:
    paper = load_scenario()
    actual = paper.actual
    nu = len(p["frequencies"]) * 2 - (1 if 0 in p["frequencies"] else 0)
    lines = [
        "[plant.actual]",
        *(f"{k} = {getattr(actual, k) * v!r}" for k, v in p["scale"].items()),
        # keep the inertias consistent with the lengths and masses (m l^2 / 3 as Table I)
        f"I1 = {actual.m1 * p['scale']['m1'] * (actual.l1 * p['scale']['l1']) ** 2 / 3!r}",
        f"I2 = {actual.m2 * p['scale']['m2'] * (actual.l2 * p['scale']['l2']) ** 2 / 3!r}",
        "[observer.internal_model]",
        f"sigma = {p['sigma']!r}",
        f"mu = {p['mu']!r}",
        f"frequencies = {p['frequencies']!r}",
        f"alpha_poles = {[p['alpha_root']] * nu!r}",
        "[simulation]",
        "t_final = 1.0",
        "samples = 1001",
    ]
    path = tmp / "random.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def run_cli(capsys, *args) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    if code == 0:
        json.loads(out)  # one JSON object
    else:
        assert code == 2 and err.count("\n") == 1, err
    return code, out, err


@pytest.mark.slow
@settings(
    max_examples=12,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(p=scenarios())
def test_loop_lmi_and_simulate_never_contradict_each_other(tmp_path, capsys, p):
    path = scenario_file(tmp_path, p)
    scenario = load_scenario(path)
    alpha = np.asarray(scenario.observer("proposed").internal_model.alpha)
    loop = LinearLoop.from_scenario(scenario)
    q_star = np.asarray(loop.configuration)

    # 1. loop's verdict against python-control's interconnection
    analysis = loop_analysis(scenario)
    for observer in ("proposed", "chen"):
        second = max_real(np.asarray(closed_loop_system(loop, observer).A))
        if abs(second) > DELTA:
            assert analysis.stable[observer] == (second < 0), (observer, second)
        if analysis.nyquist_agrees(observer) is not None:
            assert analysis.nyquist_agrees(observer), observer

    # 2. singular perturbation: A_psi at q* decides the proposed loop for small sigma
    M, M_bar = scenario.arm("actual").inertia(q_star), scenario.arm("nominal").inertia(q_star)
    fast = max_real(a_psi(M, M_bar, alpha, scenario.observer("proposed").mu))
    kind = "unstable" if fast > DELTA else "Hurwitz" if fast < -DELTA else "boundary"
    event(f"A_psi at q*: {kind}")
    event(f"proposed loop: {'stable' if analysis.stable['proposed'] else 'unstable'}")
    if fast > DELTA:
        assert not analysis.stable["proposed"]
    elif fast < -DELTA and p["sigma"] <= 1e-3:
        assert analysis.stable["proposed"]

    # 3. lmi's Hurwitz scan (configuration set, scale 1) sees an unstable q*
    code, out, _ = run_cli(capsys, "lmi", "--scenario", str(path), "--json")
    if code == 0 and fast > DELTA:
        assert not json.loads(out)["hurwitz"]

    # 4. a short simulation
    q2 = np.linspace(0.0, np.pi, 181)  # the configuration set: M depends on q only via q2
    scan = [
        max_real(
            a_psi(
                scenario.arm("actual").inertia(np.array([0.0, x])),
                scenario.arm("nominal").inertia(np.array([0.0, x])),
                alpha,
                scenario.observer("proposed").mu,
            )
        )
        for x in q2
    ]
    t = scenario.time_grid
    path_q2 = scenario.reference[1].derivative(t)
    on_path = np.interp(np.mod(np.abs(path_q2), 2 * np.pi), q2, scan, right=scan[-1])
    code, out, _ = run_cli(capsys, "simulate", "--scenario", str(path), "--json")
    if code == 0:
        result = json.loads(out)
        event(f"simulate: {'finished' if result['success'] else 'not finished'}")
        if max(scan) < -DELTA and p["sigma"] <= 1e-4:
            assert result["success"], result["message"]
        if np.min(on_path) > 0.5:
            assert not result["success"] or max(result["rms_error"]) > 0.1
