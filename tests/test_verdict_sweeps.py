"""Verdicts from the design, not from rounding or the grid (issue 23, section 2): sweeps of
``sigma`` (and of the sample period) down to the smallest value each command accepts; the
verdicts agree, or the command says why it cannot resolve the case."""

from __future__ import annotations

import numpy as np
import pytest

from imdob.cli import main
from imdob.digital.analysis import digital_analysis
from imdob.digital.linear import RHO_RESOLUTION, DigitalLoop, sigma_min
from imdob.errors import InputError
from imdob.loop.linear import LinearLoop
from imdob.loop.margins import loop_margins
from imdob.scenario.digital import DigitalSettings
from imdob.scenario.model import Scenario, load_scenario
from imdob.simulation.simulate import simulate

PAPER = load_scenario()
#: The paper's loop with any sigma in (0, 1) is stable (docs/theory.md; ``imdob loop``).
SIGMAS = (1e-3, 1e-5, 1e-7, 5e-8, 1.5e-8, 1e-9, 1e-11, 1e-12)


@pytest.fixture(scope="module")
def short() -> Scenario:
    """The paper scenario on [0, 0.5] s (the observer transient is at t ~ sigma)."""
    return PAPER.replace(t_final=0.5, samples=501)


@pytest.mark.parametrize("sigma", SIGMAS)
def test_simulate_finishes_where_the_loop_is_stable(short: Scenario, sigma: float) -> None:
    """Once "DIVERGED at t = 2.1e-08 s: |tau1| exceeded 1e+05 N m" at sigma = 1.5e-8: a
    rejected trial step of LSODA, not the solution (peak |tau| 34 N m)."""
    r = simulate(short, "proposed", sigma=sigma)
    assert r.success, r.message
    assert np.max(np.abs(r.tau)) < 100.0
    reference = simulate(short, "proposed", sigma=1e-3)
    np.testing.assert_allclose(r.metrics().rms_error, reference.metrics().rms_error, rtol=0.05)


@pytest.mark.parametrize("sigma", [1e-13, 1e-15, 1e-30])
def test_simulate_refuses_a_sigma_it_cannot_step_at(sigma: float) -> None:
    with pytest.raises(InputError, match=r"1 / \|lambda\|max must exceed eps \* t_final"):
        simulate(PAPER, "proposed", sigma=sigma)


def test_a_genuine_divergence_is_still_found_from_the_samples() -> None:
    """mu = 0.1 at sigma = 0.1 is unstable: the verdict stands, at a grid sample outside."""
    r = simulate(
        PAPER.replace(t_final=3.0, samples=3001).replace_observer("proposed", mu=0.1),
        "proposed",
        sigma=0.1,
    )
    assert r.outcome == "diverged" and 0.1 < r.t_failure < 2.0


@pytest.mark.parametrize("sample_period", [1e-4, 1e-6, 1e-9, 1e-11, 1e-13, 1e-15, 1e-20])
def test_digital_verdicts_are_resolved_or_say_why_not(sample_period: float) -> None:
    """Once every controller was "UNSTABLE (spectral radius 1.0000 > 1)" at Ts = 1e-15 s:
    rounding of poles 1 - O(Ts lambda). Computed torque and Chen's observer are stable at
    every rate up to their limits; the proposed one below its limit, 6.6e-6 s."""
    loop = LinearLoop.from_scenario(PAPER)
    for controller in ("ct", "chen", "proposed"):
        dl = DigitalLoop(loop, sample_period, controller=controller)
        expected = controller != "proposed" or sample_period < 6.6e-6
        if dl.resolved:
            assert dl.stable == expected, (controller, dl.spectral_radius)
        else:
            assert abs(1 - dl.spectral_radius) < RHO_RESOLUTION and sample_period < 1e-10
    b = sigma_min(loop, DigitalSettings(sample_period=sample_period))
    assert b.status in {"found", "unresolved"}
    if b.status == "unresolved":
        assert "cannot be resolved in double precision" in b.reason
    else:
        # sigma_min grows with Ts (the observer's gain per sample Ts mu / sigma)
        assert 140 * sample_period < b.value < 160 * sample_period  # measured 151 Ts


def test_digital_at_1e_15_s_says_it_cannot_resolve_the_rate() -> None:
    a = digital_analysis(PAPER, DigitalSettings(sample_period=1e-15), curves=False)
    assert not a.resolved() and not a.stable()
    assert "cannot be resolved in double precision" in a.verdict()
    assert a.limits["proposed"].value == pytest.approx(6.621e-6, rel=1e-3)


@pytest.mark.parametrize("sigma", [1e-3, 1e-8, 1e-15, 1e-30, 1e-39, 1e-40, 1e-43, 1.2e-44])
def test_loop_verdicts_agree_and_the_margins_do_not_depend_on_sigma(sigma: float) -> None:
    """The verdict (closed-loop poles) is stable at every sigma the loop accepts (down to
    1.1e-44 for nu = 7), and the margins of the fast loop are sigma-free (GM 0.4725, PM 98.85
    deg on joint 1). Once "inf" below sigma = 1e-39: ``1 - Q_chi`` overflowed (inf / inf) on
    the top of the band, ``|s|^7 > 1e308``."""
    loop = LinearLoop.from_scenario(PAPER.replace_observer("proposed", sigma=sigma)).joint(0)
    m = loop_margins(loop, "proposed")[0]
    assert m.stable and not m.notes
    assert m.gain_margin == pytest.approx(0.47247, rel=1e-4)
    assert m.phase_margin == pytest.approx(98.8477, rel=1e-4)
    assert m.gain_crossover * sigma == pytest.approx(8.128, rel=1e-3)  # the fast loop's


def test_loop_command_margins_at_the_smallest_sigmas(capsys) -> None:
    for sigma in ("1e-40", "1.2e-44"):
        assert main(["loop", "--sigma", sigma]) == 0
        out = capsys.readouterr().out
        assert "gain margin 0.5523 (-5.16 dB" in out and "phase margin 89.42 deg" in out
