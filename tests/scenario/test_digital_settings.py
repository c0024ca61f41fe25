"""The ``[digital]`` scenario table: keys, defaults and one-line errors."""

from __future__ import annotations

import tomllib

import pytest

from imdob.errors import InputError
from imdob.scenario.digital import (
    DEFAULTS,
    TOML_EXAMPLE,
    DigitalSettings,
    digital_from_mapping,
)


def test_the_example_is_the_defaults():
    table = tomllib.loads(TOML_EXAMPLE)["digital"]
    assert digital_from_mapping(table) == DigitalSettings() == digital_from_mapping({})
    assert set(DEFAULTS) == set(table) | {"sample_period"}
    assert DigitalSettings().sample_rate == 1000.0 and DigitalSettings().exact_sensors


def test_every_key_is_read():
    s = digital_from_mapping(
        {
            "sample_period": "1/2000",
            "method": "tustin",
            "delay": 1,
            "encoder_resolution": "2*pi/2**16",
            "velocity": "difference",
            "velocity_cutoff": 150,
            "angle_noise": 1e-6,
            "noise_seed": 7,
            "torque_limits": [40, 15],
            "frequency_mismatch": 0.01,
        }
    )
    assert s.sample_rate == pytest.approx(2000.0)
    assert (s.method, s.delay, s.velocity, s.noise_seed) == ("tustin", 1, "difference", 7)
    assert s.encoder_resolution == pytest.approx(9.587e-5, rel=1e-3)
    assert s.torque_limits == (40.0, 15.0) and s.frequency_mismatch == (0.01,)
    assert s.mismatch_factors(4) == (1.01,) * 4 and not s.exact_sensors
    assert digital_from_mapping({"torque_limits": []}).torque_limits is None
    assert s.to_dict()["sample_rate"] == pytest.approx(2000.0)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"sample_rate": 0}, "digital.sample_rate must be finite and > 0 (Hz), got 0.0"),
        ({"sample_rate": -5}, "digital.sample_rate must be finite and > 0 (Hz), got -5.0"),
        ({"sample_rate": float("inf")}, "digital.sample_rate must be"),
        ({"sample_rate": float("nan")}, "digital.sample_rate must be"),
        (
            {"sample_period": "-1e-3"},
            "digital.sample_period must be finite and > 0 (s), got -0.001",
        ),
        ({"sample_rate": 1e3, "sample_period": 1e-3}, "not be given together with sample_rate"),
        ({"method": "foh"}, "digital.method must be one of 'zoh', 'tustin', 'euler', got 'foh'"),
        ({"delay": 2}, "digital.delay must be 0 or 1 (samples), got 2"),
        ({"delay": 0.5}, "digital.delay must be an integer in decimal digits"),
        ({"delay": True}, "digital.delay must be an integer in decimal digits"),
        ({"encoder_resolution": -1e-4}, "digital.encoder_resolution must be finite and >= 0"),
        ({"angle_noise": -1}, "digital.angle_noise must be finite and >= 0, got -1.0"),
        ({"velocity_noise": -1}, "digital.velocity_noise must be finite and >= 0"),
        ({"velocity": "tacho"}, "digital.velocity must be one of 'exact', 'difference'"),
        ({"velocity": "difference", "velocity_noise": 0.1}, "digital.velocity_noise must be 0"),
        ({"torque_limits": [10, -1]}, "digital.torque_limits must be finite limits > 0"),
        ({"torque_limits": "10"}, "digital.torque_limits must be an array of numbers"),
        ({"frequency_mismatch": [0.1, -1.5]}, "digital.frequency_mismatch must contain"),
        ({"noise_seed": -1}, "digital.noise_seed must be an integer >= 0, got -1"),
        ({"rate": 1000}, "unknown scenario key 'digital.rate' (known keys here:"),
    ],
)
def test_bad_values_are_one_line_naming_key_value_and_rule(table, message):
    with pytest.raises(InputError) as info:
        digital_from_mapping(table)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_key_path_and_command_line_names():
    with pytest.raises(InputError, match=r"^mine\.digital\.delay must be 0 or 1"):
        digital_from_mapping({"delay": 3}, "mine.digital")
    with pytest.raises(InputError, match=r"^--encoder-resolution must be finite and >= 0"):
        digital_from_mapping({"encoder_resolution": -1.0}, "--")


def test_checks_against_the_scenario():
    s = DigitalSettings(torque_limits=(1.0, 2.0), frequency_mismatch=(0.0, 0.1, 0.2, 0.3))
    assert s.validate_for(2, 10.0, 4) is s
    with pytest.raises(InputError, match=r"digital\.torque_limits must have one limit per joint"):
        s.validate_for(3, 10.0, 4)
    with pytest.raises(InputError, match="--sample-period must be at most the horizon"):
        DigitalSettings(sample_period=2.0).validate_for(2, 1.0, 4, "--")
    with pytest.raises(InputError, match="frequency_mismatch must have one value or one per"):
        s.validate_for(2, 10.0, 3)
