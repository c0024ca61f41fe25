"""Scenarios (Section V, Table I in TOML): the paper's values, overlays, and validation."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from imdob.errors import InputError
from imdob.scenario.model import load_scenario, signals_at

PAPER = load_scenario()


def test_paper_scenario_is_table_1_and_section_5() -> None:
    s = PAPER
    assert (s.nominal.m1, s.nominal.m2, s.nominal.l1, s.nominal.l2) == (3.0, 2.0, 0.75, 0.75)
    assert (s.actual.m1, s.actual.m2, s.actual.l1, s.actual.l2) == (3.3, 1.85, 0.685, 0.8)
    assert (s.nominal.I1, s.nominal.I2, s.actual.I1, s.actual.I2) == (0.5625, 0.375, 0.516, 0.3947)
    assert s.nominal.lc1 == s.nominal.l1 / 2 and s.actual.lc2 == s.actual.l2 / 2  # ambiguity 3
    proposed = s.observer("proposed")
    assert (s.kp, s.kd, proposed.mu, proposed.sigma) == (45.0, 10.0, 50.0, 0.001)
    assert s.observer("chen").c == 1000.0
    assert s.q0 == (0.17, 0.61) and s.dq0 == (0.0, 0.0)
    # from the disturbance
    assert proposed.internal_model.disturbance.frequencies == (0.0, 2.0, 3.0, 5.0)
    assert proposed.alpha_poles == (-1.0,) * 7  # ambiguity 1: default all at -1
    assert s.inertia_model == "consistent"  # ambiguity 2
    assert s.time_grid.size == 10001 and s.time_grid[-1] == 10.0


def test_reference_and_disturbance_signals() -> None:
    """qd1 = pi/6 sin(pi t/5), qd2 = pi/12 + pi/6 cos(pi t/5); tau_d as in Section V."""
    t = np.linspace(0, 10, 101)
    w = math.pi / 5
    qd = signals_at(PAPER.reference, t)
    np.testing.assert_allclose(qd[0], math.pi / 6 * np.sin(w * t), atol=1e-15)
    np.testing.assert_allclose(qd[1], math.pi / 12 + math.pi / 6 * np.cos(w * t), atol=1e-15)
    np.testing.assert_allclose(
        signals_at(PAPER.reference, t, 2)[1], -math.pi / 6 * w * w * np.cos(w * t), atol=1e-15
    )
    d = signals_at(PAPER.disturbance, t)
    d1 = 5 * np.sin(2 * t + math.pi / 5) + 3 * np.sin(3 * t + math.pi / 6) + np.sin(5 * t) + 3
    d2 = (
        2 * np.sin(2 * t + math.pi / 12)
        + 3 * np.sin(3 * t + math.pi / 3)
        + 4.5 * np.sin(5 * t + math.pi / 6)
        + 5
    )
    np.testing.assert_allclose(d, [d1, d2], atol=1e-13)


def test_user_file_overlays_the_paper(tmp_path: Path) -> None:
    path = tmp_path / "mine.toml"
    path.write_text(
        '[controller]\nkp = "3*15"\n[observer.internal_model]\nsigma = "1/100"\n'
        "[plant.actual]\nm2 = 2.5\n"
    )
    s = load_scenario(path)
    assert s.name == "mine" and s.kp == 45.0 and s.actual.m2 == 2.5
    assert s.observer("proposed").sigma == 0.01
    assert s.actual.m1 == PAPER.actual.m1 and s.reference == PAPER.reference


def test_legacy_controller_keys_are_read_with_a_note(tmp_path: Path) -> None:
    path = tmp_path / "old.toml"
    path.write_text("[controller]\nsigma = 0.01\nchen_c = 300\n")
    with pytest.warns(FutureWarning) as notes:
        s = load_scenario(path)
    assert [str(n.message) for n in notes] == [  # one line per key moved
        f"old.toml: controller.{old} is deprecated; write it as observer.{new} (read as such; "
        "the old spelling goes in the next release)"
        for old, new in (("sigma", "internal_model.sigma"), ("chen_c", "chen.c"))
    ]
    assert s.observer("chen").c == 300.0 and s.observer("proposed").sigma == 0.01
    path.write_text("[controller]\nsigma = 0.01\n[observer.internal_model]\nsigma = 0.02\n")
    with pytest.raises(InputError, match="must not both be given"):
        load_scenario(path)


def test_replace_revalidates() -> None:
    changed = PAPER.replace_observer("proposed", sigma=0.1)
    assert changed.observer("proposed").internal_model.sigma == 0.1
    with pytest.raises(InputError, match="sigma must be in"):
        PAPER.replace_observer("proposed", sigma=1.0)


BAD = [
    ("[controller]\nkp = -1.0\n", "Ae = [[0, I], [-kp I, -kd I]] Hurwitz"),
    ("[controller]\nkd = 0\n", "Ae = [[0, I], [-kp I, -kd I]] Hurwitz"),
    ("[observer.internal_model]\nmu = 0\n", "observer.internal_model.mu must be > 0"),
    ("[observer.chen]\nc = -5\n", "observer.chen.c must be > 0"),
    ("[observer.internal_model]\nsigma = 1.5\n", "observer.internal_model.sigma must be in (0, 1)"),
    ("[observer.internal_model]\nsigma = 0\n", "observer.internal_model.sigma must be in (0, 1)"),
    ("[plant]\ngravity = -9.81\n", "plant.gravity must be >= 0"),
    ("[initial]\nq = [0.1]\n", "initial.q must have length n = 2"),
    ("[initial]\ndq = [0, 0, 0]\n", "initial.dq must have length n = 2"),
    ("[simulation]\nt_final = 0\n", "simulation.t_final must be > 0"),
    ("[simulation]\nsamples = 1\n", "simulation.samples must be >= 2"),
    ("[simulation]\nsamples = 10.5\n", "simulation.samples must be an integer"),
    ("[plant.actual]\nm1 = -3\n", "plant.actual.m1 must be > 0"),
    ("[plant.nominal]\nl2 = 0\n", "plant.nominal.l2 must be > 0"),
    ("[plant.actual]\nI2 = -0.1\n", "plant.actual.I2 must be > 0"),
    ("[plant.actual]\nlc1 = 0\n", "plant.actual.lc1 must be > 0"),
    ("[plant]\ninertia_model = 'other'\n", "plant.inertia_model must be one of"),
    ("[observer.internal_model]\nalpha_poles = [-1, -1]\n", "alpha_poles must have nu = 7 entries"),
    (
        "[observer.internal_model]\nalpha_poles = [1, -1, -1, -1, -1, -1, -1]\n",
        "open left half-plane",
    ),
    ("[controller]\ngain = 3\n", "unknown scenario key 'controller.gain'"),
    ("[plant.actual]\nmass = 3\n", "unknown scenario key 'plant.actual.mass'"),
    ("[controller]\nkp = 'import os'\n", "controller.kp must be a number or an arithmetic"),
    ("[controller]\nkp = true\n", "controller.kp must be a number"),
    ("controller = 3\n", "controller must be a table"),
]


def test_zero_gravity_is_an_arm_in_a_horizontal_plane(tmp_path: Path) -> None:
    path = tmp_path / "flat.toml"
    path.write_text("[plant]\ngravity = 0\n")
    assert load_scenario(path).gravity == 0.0


def test_missing_and_non_toml_files(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="--scenario must be an existing file"):
        load_scenario(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[controller]\nkp = = 3\n")
    with pytest.raises(InputError, match=r"valid TOML.*line 2, column 6"):
        load_scenario(bad)
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(InputError, match="UTF-8"):
        load_scenario(binary)


NEW_RULES = [
    ('name = ""\n', "name must be a folder name"),
    ('name = "../../escaped"\n', "name must be a folder name"),
    ('name = "a/b"\n', "name must be a folder name"),
    ('name = ".."\n', "name must be a folder name"),
    ('name = "a\\nb"\n', "name must be a folder name"),
    (
        "[observer.internal_model]\nfrequencies = [2, 3, 2]\n",
        "observer.internal_model.frequencies must not repeat",
    ),
    (
        "[observer.internal_model]\nfrequencies = [1e200]\n",
        "observer.internal_model.frequencies must keep prod (1 + w^2)",
    ),
    (
        "[observer.internal_model]\nfrequencies = [0, 1e-200]\n",
        "observer.internal_model.frequencies must be 0 or >= 1.49e-154",
    ),
    (
        "[observer.internal_model]\nalpha_poles = [-1, -1]\n",
        "observer.internal_model.alpha_poles must have nu = 7 entries",
    ),
    (
        "[observer.internal_model]\nalpha_poles = [-1e308, -1, -1, -1, -1, -1, -1]\n",
        "observer.internal_model.alpha_poles must give p_alpha finite coefficients "
        "(a root is too large), "
        "got -1e+308",
    ),
    (
        "[observer.internal_model]\n"
        "alpha_poles = [-1e-308, -1e-308, -1e-308, -1e-308, -1, -1, -1]\n",
        "observer.internal_model.alpha_poles must give a p_alpha that is Hurwitz in double "
        "precision",
    ),
    (
        '[[disturbance]]\noffset = 0\nsinusoids = [{amplitude = 1, frequency = "1e200"}]\n'
        "[[disturbance]]\noffset = 0\n",
        "observer.internal_model.frequencies (from the disturbance) must keep prod (1 + w^2)",
    ),
    (
        "[observer.internal_model]\nsigma = 1e-308\n",
        "observer.internal_model.sigma must be >= 1.1e-44 for nu = 7 (sigma^nu must not "
        "underflow), got 1e-308",
    ),
    ("[simulation]\nsamples = 1000000000\n", "simulation.samples must be <= 1000000"),
    ('[controller]\nkp = "((9**64)**64)**64"\n', "controller.kp must be finite"),
    ('[controller]\nkp = "pi/0"\n', "controller.kp must not divide by zero, got 'pi/0'"),
    ('[simulation]\nt_final = "1e-400"\n', "simulation.t_final must be representable as a double"),
    ('[controller]\nkp = "ｐｉ"\n', "controller.kp must be a number or an arithmetic expression"),
    # Python's other literal forms are not decimal numbers (issue 14: "0x10" was 16)
    ('[controller]\nkp = "0x10"\n', "(decimal, not 0x10, 0o17, 0b1010 or 1_000), got '0x10'"),
    ('[controller]\nkp = "1_000"\n', "controller.kp must be a number or an arithmetic expression"),
    ('[controller]\nkp = "0b101 + 1"\n', "controller.kp must be a number or an arithmetic"),
]


@pytest.mark.parametrize(
    ("text", "message"), BAD + NEW_RULES, ids=[m for _, m in BAD] + [t for t, _ in NEW_RULES]
)
def test_bad_scenario_names_the_key(tmp_path: Path, text: str, message: str) -> None:
    """Bad values, values a double cannot carry, path-like names and huge runs are refused
    up front, naming the key path."""
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputError) as info:
        load_scenario(path)
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_large_exponents_evaluate_in_floats(tmp_path: Path) -> None:
    """``2**100`` is a finite double (it used to be refused: exponent > 64)."""
    path = tmp_path / "ok.toml"
    path.write_text('[controller]\nkp = "2**100"\n', encoding="utf-8")
    assert load_scenario(path).kp == 2.0**100


@pytest.mark.skipif(not Path("/proc/self/mem").exists(), reason="needs Linux /proc")
def test_unreadable_file_is_an_input_error() -> None:
    with pytest.raises(
        InputError, match="--scenario must be a readable file, got '/proc/self/mem'"
    ):
        load_scenario("/proc/self/mem")


def test_deeply_nested_toml_is_an_input_error(tmp_path: Path) -> None:
    path = tmp_path / "deep.toml"
    path.write_text("x = " + "[" * 5000 + "]" * 5000, encoding="utf-8")
    with pytest.raises(
        InputError, match=r"must be valid TOML, got .*: arrays or tables nested too"
    ):
        load_scenario(path)


def test_an_edited_dump_is_named_after_its_file(tmp_path: Path) -> None:
    """``imdob scenario > mine.toml``, edit, load: the scenario is "mine", not "paper", and the
    description no longer claims Table I parameters (issue 14, item 2)."""
    from imdob.scenario.model import scenario_template_text

    path = tmp_path / "mine.toml"
    path.write_text(scenario_template_text().replace("m2 = 1.85", "m2 = 5.0"), encoding="utf-8")
    mine = load_scenario(path)
    assert mine.name == "mine"
    assert mine.actual.m2 == 5.0
    assert "Table I parameters" not in mine.description
    assert "mine.toml" in mine.description
    # the template carries the paper's values otherwise, and says how naming works
    untouched = tmp_path / "copy.toml"
    untouched.write_text(scenario_template_text(), encoding="utf-8")
    copy = load_scenario(untouched)
    assert copy.name == "copy"
    assert copy.to_dict() | {"name": "paper", "description": PAPER.description} == PAPER.to_dict()
    assert "named after the file" in scenario_template_text()


def test_a_file_that_sets_its_name_keeps_it(tmp_path: Path) -> None:
    path = tmp_path / "mine.toml"
    path.write_text('name = "study-3"\ndescription = "heavier link 2"\n', encoding="utf-8")
    scenario = load_scenario(path)
    assert (scenario.name, scenario.description) == ("study-3", "heavier link 2")
