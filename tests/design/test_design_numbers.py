"""The design's numbers against independent references.

* the disturbance phasors against the scenario's signals evaluated directly;
* the residual phasors against ``(M - M-bar) qd'' + N - N-bar`` computed here from the arms at
  times between the fit's points;
* the predicted steady-state error of a sampled loop against a sampled-data run of the
  nonlinear arm (a different method: time integration, the arm's full dynamics);
* the search on the paper arm: the written scenario, read back by ``imdob digital
  --simulate``, gives the design's measured error, and the proposed observer's is at least 25
  times below the tuned Chen's (the paper's claim at 1 kHz with one sample of delay).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from imdob.cli import main
from imdob.design.evaluate import ct_radii, evaluate
from imdob.design.samples import design_samples
from imdob.digital.simulate import simulate_digital
from imdob.loop.linear import default_configuration
from imdob.scenario.design import design_from_mapping
from imdob.scenario.model import load_scenario, signals_at

NAMES = ("proposed", "chen", "dob", "eso")


def _phasor_signal(phasors, t: np.ndarray) -> np.ndarray:
    return np.real(np.einsum("kj,kt->jt", phasors.P, np.exp(1j * np.outer(phasors.omega, t))))


def test_disturbance_phasors_are_the_signals() -> None:
    scenario = load_scenario()
    samples = design_samples(scenario, design_from_mapping({}, NAMES))
    t = np.linspace(0.0, 7.3, 501)
    np.testing.assert_allclose(
        _phasor_signal(samples.disturbance, t), signals_at(scenario.disturbance, t), atol=1e-12
    )


def test_residual_phasors_reproduce_the_model_residual_between_fit_points() -> None:
    scenario = load_scenario()
    samples = design_samples(scenario, design_from_mapping({}, NAMES))
    actual, nominal = scenario.arm("actual"), scenario.arm("nominal")
    t = np.random.default_rng(3).uniform(0.0, scenario.t_final, 200)
    qd, dqd, ddqd = (signals_at(scenario.reference, t, k).T for k in range(3))
    r = np.array(
        [
            (actual.inertia(q) - nominal.inertia(q)) @ a + actual.bias(q, v) - nominal.bias(q, v)
            for q, v, a in zip(qd, dqd, ddqd, strict=True)
        ]
    ).T
    fit = _phasor_signal(samples.residual, t)
    # the reference is periodic at pi/5 rad/s and the rigid-body terms are smooth in it: the
    # harmonics up to 3 carry all but ~2e-4 of the rms (measured); 1e-3 of the peak allows it
    assert np.max(np.abs(fit - r)) < 1e-3 * np.max(np.abs(r))
    assert samples.residual.fit_error < 1e-3


def test_predicted_error_agrees_with_a_sampled_data_run() -> None:
    """Chen's observer at c = 300, 1 kHz, tustin, one delay: the linear prediction (a bound:
    the sum of the harmonics' amplitudes, worst sample and mismatch) against the nonlinear
    run's max |e| over [5, 10] s."""
    scenario = load_scenario()
    req = design_from_mapping({"mismatch_band": 0}, NAMES)
    samples = design_samples(scenario, req)
    observer = scenario.observer("chen").replace(c=300.0)
    ct = ct_radii(samples, req, scenario.kp, scenario.kd)
    predicted = evaluate(observer, 300.0, samples, req, scenario.kp, scenario.kd, ct)
    run = simulate_digital(scenario, req.digital, observer)
    measured = max(run.metrics().ss_max_error)
    # measured 1.93e-3 predicted, 1.74e-3 run: the bound over the samples is above the run and
    # within 30 % (the linearisation at frozen configurations is the difference)
    assert measured <= predicted.predicted_error <= 1.3 * measured
    assert predicted.violated(req.radius_margin) is None


@pytest.fixture(scope="module")
def paper_design(tmp_path_factory):
    out = tmp_path_factory.mktemp("design") / "paper"
    assert main(["design", "--out", str(out), "--json", "--time-budget", "200"]) == 0
    return out


@pytest.mark.slow
def test_paper_design_beats_the_tuned_chen_by_25x_confirmed_by_imdob_digital(
    paper_design, capsys
) -> None:
    capsys.readouterr()
    data = json.loads((paper_design / "design.json").read_text())
    proposed = data["observers"]["proposed"]["run"]["ss_max_error"]
    chen = data["observers"]["chen"]["run"]["ss_max_error"]
    assert chen / proposed >= 25
    assert data["certificate"]["status"] in ("found", "proved impossible", "inconclusive")
    # every other command reads the written scenario; imdob digital --simulate confirms it
    designed = paper_design / "designed.toml"
    assert main(["digital", "--scenario", str(designed), "--simulate", "proposed", "--json"]) == 0
    run = json.loads(capsys.readouterr().out)["simulation"]
    assert max(run["metrics"]["ss_max_error"]) == pytest.approx(proposed, rel=1e-12)
    for name in ("design.md", "design_tradeoff.png"):
        assert (paper_design / name).stat().st_size > 0
    chosen = data["observers"]["proposed"]["chosen"]["parameters"]
    assert load_scenario(designed).observer("proposed").to_table() == chosen


def test_a_restricted_search_from_the_api_and_its_figure() -> None:
    """One observer, one configuration, one finalist: the API path end to end, and a
    readable figure (tick labels apart, no empty panel, one legend). One configuration is too
    thin a sample: the best candidate there (c = 107 max m-bar) diverges on the arm at 2.9 s,
    and the search goes on to the next ones."""
    import matplotlib

    matplotlib.use("Agg")
    from figure_checks import assert_readable

    from imdob.design.search import design
    from imdob.scenario.design import design_from_mapping as requirements

    req = requirements({"observers": ["chen"], "configurations": 1, "finalists": 1}, NAMES)
    result = design(load_scenario().replace(design=req))
    chen = result.observer("chen")
    assert chen.chosen is not None and chen.run.accepted
    assert not chen.runs[0][1].accepted and len(chen.runs) > 1
    assert chen.chosen.violated(req.radius_margin) is None
    # the chosen candidate is the best-predicted one whose run holds
    feasible = [p for p in chen.scans[0].points if p.violated(req.radius_margin) is None]
    tried = {id(p) for p, _ in chen.runs}
    better = [p for p in feasible if p.predicted_error < chen.chosen.predicted_error]
    assert all(id(p) in tried for p in better)
    assert_readable(result.plot())


def test_the_radius_boundary_is_where_the_sampled_data_run_diverges() -> None:
    """Chen's observer at 1 kHz, tustin, one delay: bisect the bandwidth where the worst
    sample's spectral radius crosses 1; 10 % below it the nonlinear run finishes, 10 % above
    it diverges (the verdict against a second route, a simulation, near its boundary)."""
    scenario = load_scenario()
    req = design_from_mapping({"observers": ["chen"]}, NAMES)
    samples = design_samples(scenario, req)
    q_star = np.array(default_configuration(scenario))  # the families' scale of c
    scale = float(np.diag(scenario.arm("nominal").inertia(q_star)).max())

    def radius(w: float) -> float:
        observer = scenario.observer("chen").replace(c=w * scale)
        return evaluate(observer, w, samples, req, scenario.kp, scenario.kd).radius

    lo, hi = 10.0, 1000.0
    assert radius(lo) < 1 < radius(hi)
    for _ in range(30):
        mid = (lo * hi) ** 0.5
        lo, hi = (mid, hi) if radius(mid) < 1 else (lo, mid)
    below = simulate_digital(
        scenario, req.digital, scenario.observer("chen").replace(c=0.9 * lo * scale)
    )
    above = simulate_digital(
        scenario, req.digital, scenario.observer("chen").replace(c=1.1 * hi * scale)
    )
    assert below.success and not above.success
