"""Campaign axes on the actual arm's friction and actuator lag (issue 20)."""

from __future__ import annotations

import pytest

from imdob.campaign.cases import case_at, case_scenario
from imdob.campaign.keys import apply_values, base_value, parameter_keys, scenario_mapping
from imdob.campaign.spec import load_campaign
from imdob.errors import InputError
from imdob.plant.friction import ActuatorLag, JointFriction
from imdob.scenario.model import load_scenario, scenario_from_mapping

CAMPAIGN = """
name = "rough"
scenario = "short.toml"
outputs = ["simulation"]

[grid]
friction_coulomb = [0.0, 0.5]
actuator_lag = [0.0, 0.004]
"""


def test_friction_and_lag_axes_reach_the_case_scenarios(tmp_path):
    (tmp_path / "short.toml").write_text("[simulation]\nt_final = 1.0\nsamples = 1001\n")
    path = tmp_path / "c.toml"
    path.write_text(CAMPAIGN, encoding="utf-8")
    c = load_campaign(path)
    assert c.shape == (2, 2)
    scenarios = [case_scenario(c, case_at(c, k)) for k in range(c.cases)]
    # the first axis is the slowest: (0, 0), (0, 4 ms), (0.5, 0), (0.5, 4 ms)
    assert [s.actuator for s in scenarios[::2]] == [None, None]
    assert [s.actuator for s in scenarios[1::2]] == [ActuatorLag((0.004, 0.004))] * 2
    assert [s.friction.coulomb for s in scenarios] == [(0.0, 0.0)] * 2 + [(0.5, 0.5)] * 2
    assert all(s.friction.viscous == (0.0, 0.0) for s in scenarios)
    assert all(s.arm("nominal") == load_scenario().arm("nominal") for s in scenarios)


def test_a_scenario_with_friction_keeps_it_in_its_mapping_and_sweeps_from_it():
    base = load_scenario().replace(
        friction=JointFriction((0.3, 0.1), (0.5, 0.2), smoothing_velocity=0.01),
        actuator=ActuatorLag((0.002, 0.003)),
    )
    mapping = scenario_mapping(base)
    assert scenario_from_mapping(mapping) == base  # a campaign's cases keep the friction
    keys = parameter_keys(mapping)
    assert keys["plant.actual.friction.coulomb[1]"] == "number"
    assert keys["plant.actual.actuator.time_constant"] == "numbers"
    assert base_value(mapping, "plant.actual.friction_viscous") == 0.3
    assert base_value(mapping, "plant.actual.actuator_lag") == 0.002
    changed = apply_values(mapping, {"plant.actual.friction_viscous": 1.0})
    friction = changed["plant"]["actual"]["friction"]
    assert friction["viscous"] == [1.0, 1.0] and friction["coulomb"] == [0.5, 0.2]
    assert friction["smoothing_velocity"] == 0.01
    # the lag's 0 removes it; a negative lag is one line
    assert (
        "actuator"
        not in apply_values(mapping, {"plant.actual.actuator_lag": 0.0})["plant"]["actual"]
    )
    with pytest.raises(InputError, match=r"plant.actual.actuator_lag must be >= 0"):
        apply_values(mapping, {"plant.actual.actuator_lag": -1.0})
    assert "friction" not in scenario_mapping(load_scenario())["plant"]["actual"]
