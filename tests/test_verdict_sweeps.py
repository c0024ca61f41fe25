"""Verdicts from the design, not from rounding or the grid (issue 23, section 2): sweeps of
``sigma`` (and of the sample period) down to the smallest value each command accepts; the
verdicts agree, or the command says why it cannot resolve the case."""

from __future__ import annotations

import numpy as np
import pytest

from imdob.errors import InputError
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
    r = simulate(PAPER.replace(mu=0.1, t_final=3.0, samples=3001), "proposed", sigma=0.1)
    assert r.outcome == "diverged" and 0.1 < r.t_failure < 2.0
