"""Why ``[design]`` defaults to tustin (docs/theory.md section 15, README "Why tustin").

On the paper arm with the model exact (actual = nominal), no disturbance and no gravity,
computed torque alone tracks the reference to a few 1e-6 rad. The internal-model observer that
``imdob design`` tunes for zoh (sigma 0.0955, roots -1, mu = [61.6, 10.5]) adds an error of
order ``Ts`` with the zero-order-hold equivalent of ``C(s)``, and none with the bilinear or
Euler one (their error is the continuous loop's). No computation delay here: the effect is the
equivalent's, not the delay's.
"""

from __future__ import annotations

import pytest

from imdob.digital.simulate import simulate_digital
from imdob.scenario.digital import digital_from_mapping
from imdob.scenario.model import Signal, load_scenario
from imdob.simulation.simulate import simulate


def _setting():
    paper = load_scenario()
    exact = paper.replace(actual=paper.nominal, disturbance=(Signal(0.0), Signal(0.0)), gravity=0.0)
    observer = paper.observer("proposed").replace(
        sigma=0.09552, alpha_poles=[-1.0 + 0j] * 7, mu=(61.6, 10.5)
    )
    return exact, observer


def _error(method: str, rate: float) -> float:
    scenario, observer = _setting()
    settings = digital_from_mapping({"sample_rate": rate, "method": method})
    return max(simulate_digital(scenario, settings, observer).metrics().ss_max_error)


@pytest.mark.slow
def test_the_zoh_equivalent_tracks_with_an_error_of_order_ts() -> None:
    scenario, observer = _setting()
    continuous = max(
        simulate(scenario.with_observer(observer), "proposed").metrics().ss_max_error
    )  # fmt: skip
    ct = max(
        simulate_digital(scenario, digital_from_mapping({}), "ct")
        .metrics().ss_max_error
    )  # fmt: skip
    zoh_1k, zoh_4k = _error("zoh", 1000.0), _error("zoh", 4000.0)
    tustin_1k, tustin_4k = _error("tustin", 1000.0), _error("tustin", 4000.0)
    assert ct < 1e-5  # computed torque alone: the sampled outer loop tracks
    # zoh: 1.9e-3 at 1 kHz, 4.2e-4 at 4 kHz measured: first order in Ts (ratio 4.5, 4 expected)
    assert zoh_1k > 50 * tustin_1k
    assert 3.0 < zoh_1k / zoh_4k < 6.0
    # tustin: the continuous loop's error at both rates (3.5e-5 measured)
    for e in (tustin_1k, tustin_4k, _error("euler", 1000.0)):
        assert e == pytest.approx(continuous, rel=0.3)
