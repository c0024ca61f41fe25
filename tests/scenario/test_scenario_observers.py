"""A scenario's observers: one instance each, changed by with_observer / replace_observer.

The references are scenario files read by the loader (an independent path: the observers'
``from_table``), never the methods under test.
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pytest

from imdob.campaign.keys import scenario_mapping
from imdob.errors import InputError
from imdob.observer import OBSERVERS, ChenObserver, ClassicalDOB, InternalModelObserver
from imdob.scenario.model import LEGACY_OBSERVER_KEYS, Scenario, load_scenario
from imdob.scenario.toml_text import scenario_toml

PAPER = load_scenario()


def _loaded(tmp_path: Path, text: str) -> Scenario:
    path = tmp_path / "case.toml"
    path.write_text(text, encoding="utf-8")
    return load_scenario(path)


def _q_chi(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    im = scenario.observer("proposed").internal_model
    return im.numerator, im.denominator


def test_the_observer_fields_are_gone() -> None:
    fields = {f.name for f in dataclasses.fields(Scenario)}
    assert not fields & set(LEGACY_OBSERVER_KEYS)
    assert not fields & {"internal_model"}


def test_replace_of_an_old_field_names_the_call_to_use() -> None:
    with pytest.raises(TypeError, match=r"use replace_observer\('chen', c=\.\.\.\)$"):
        PAPER.replace(chen_c=3.0)
    with pytest.raises(TypeError, match=r"use replace_observer\('proposed', sigma=\.\.\.\)$"):
        PAPER.replace(sigma=0.1)


def test_the_loader_holds_the_paper_observers_and_the_configured_ones(tmp_path: Path) -> None:
    assert [o.name for o in PAPER.configured_observers] == ["proposed", "chen"]
    s = _loaded(tmp_path, "[observer.dob]\nomega_q = 200\n")
    assert [o.name for o in s.configured_observers] == ["proposed", "chen", "dob"]
    assert s.observer("dob") == ClassicalDOB(omega_q=200.0)
    # one instance per registered observer, in registry order, defaults for those not held
    assert [o.name for o in PAPER.observers] == list(OBSERVERS)
    assert PAPER.observer("dob") == ClassicalDOB()


def test_replace_observer_sigma_is_the_file_with_that_sigma(tmp_path: Path) -> None:
    changed = PAPER.replace_observer("proposed", sigma=0.01)
    loaded = _loaded(tmp_path, "[observer.internal_model]\nsigma = 0.01\n")
    # bit-identical: the same alpha coefficients and sigma give the same floats
    for a, b in zip(_q_chi(changed), _q_chi(loaded), strict=True):
        np.testing.assert_array_equal(a, b)
    assert changed.observer("proposed") == loaded.observer("proposed")
    assert changed == dataclasses.replace(loaded, name=PAPER.name, description=PAPER.description)


def test_with_observer_frequencies_and_roots_is_the_file_with_them(tmp_path: Path) -> None:
    observer = PAPER.observer("proposed").replace(
        frequencies=(0.0, 1.0), alpha_poles=(-2.0 + 0j, -1 + 1j, -1 - 1j)
    )
    changed = PAPER.with_observer(observer)
    loaded = _loaded(
        tmp_path,
        "[observer.internal_model]\nfrequencies = [0, 1]\n"
        "alpha_poles = [-2, {re = -1, im = 1}, {re = -1, im = -1}]\n",
    )
    for a, b in zip(_q_chi(changed), _q_chi(loaded), strict=True):
        np.testing.assert_array_equal(a, b)
    assert changed.observer("proposed") == loaded.observer("proposed")


def test_replace_observer_of_chen_and_a_new_dob(tmp_path: Path) -> None:
    changed = PAPER.replace_observer("chen", c=300.0).with_observer(ClassicalDOB(omega_q=200.0))
    loaded = _loaded(tmp_path, "[observer.dob]\nomega_q = 200\n[observer.chen]\nc = 300\n")
    assert changed.configured_observers == loaded.configured_observers
    assert changed.observer("chen").c == 300.0 and PAPER.observer("chen").c == 1000.0


def test_a_per_joint_mu_of_the_wrong_length_is_refused_with_the_key() -> None:
    with pytest.raises(
        InputError,
        match=r"^observer\.internal_model\.mu must be one number or have one entry per joint "
        r"\(2\), got \[50\.0, 12\.0, 3\.0\]$",
    ):
        PAPER.replace_observer("proposed", mu=(50.0, 12.0, 3.0))
    assert PAPER.replace_observer("proposed", mu=(50.0, 12.0)).observer("proposed").mu == (
        50.0,
        12.0,
    )


def test_an_underflowing_sigma_is_refused_by_the_observer() -> None:
    with pytest.raises(InputError, match=r"^observer\.internal_model\.sigma must be >= 1\.1e-44"):
        PAPER.replace_observer("proposed", sigma=1e-300)


class _Unregistered(ChenObserver):
    """A Chen observer under a name the registry does not know."""

    name = "unregistered"


@pytest.mark.parametrize("thing", ["chen", 3.0, object(), _Unregistered(5.0)])
def test_what_is_not_a_registered_observer_is_refused(thing: object) -> None:
    with pytest.raises(InputError, match=r"^observer must be an instance of a registered observer"):
        PAPER.with_observer(thing)  # type: ignore[arg-type]
    with pytest.raises(
        InputError, match=r"^configured_observers\[1\] must be an instance of a registered"
    ):
        PAPER.replace(configured_observers=(ChenObserver(), thing))


def test_two_instances_of_one_observer_are_refused() -> None:
    with pytest.raises(
        InputError,
        match=r"^configured_observers must hold at most one instance per observer, got 'chen'$",
    ):
        PAPER.replace(configured_observers=(ChenObserver(1.0), ChenObserver(2.0)))


def test_the_held_observers_are_in_registry_order() -> None:
    proposed, chen = PAPER.configured_observers
    swapped = PAPER.replace(configured_observers=(ClassicalDOB(), chen, proposed))
    assert [o.name for o in swapped.configured_observers] == ["proposed", "chen", "dob"]


def test_to_dict_holds_every_observer_table_and_no_old_keys() -> None:
    data = PAPER.replace_observer("proposed", sigma=0.02).to_dict()
    assert not set(data) & set(LEGACY_OBSERVER_KEYS)
    assert list(data["observers"]) == list(OBSERVERS)
    assert data["observers"]["proposed"]["sigma"] == 0.02
    assert data["observers"]["chen"] == {"c": 1000.0}
    assert data["observers"]["dob"] == ClassicalDOB().to_table()


def test_a_changed_scenario_is_written_and_read_back_equal(tmp_path: Path) -> None:
    scenario = PAPER.replace_observer(
        "proposed", mu=(40.0, 10.0), alpha_poles=(-2.0 + 0j, -1 + 1j, -1 - 1j, -1, -1, -1, -1)
    ).with_observer(ClassicalDOB(omega_q=300.0, order=3))
    text = scenario_toml(scenario_mapping(scenario))
    assert tomllib.loads(text)["observer"]["internal_model"]["mu"] == [40.0, 10.0]
    assert "mu" not in tomllib.loads(text)["controller"]
    back = _loaded(tmp_path, text)
    assert back == scenario
    assert isinstance(back.observer("proposed"), InternalModelObserver)
