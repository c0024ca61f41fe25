"""Campaigns without a cluster: the file, its keys, the cases and draws, rows, resuming, report.

Runs with a Dask cluster are in ``test_campaign_dask.py``; the helpers both use are in
``campaign_files.py``.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import tomllib
import warnings
from html.parser import HTMLParser
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from campaign_files import SMALL, run_in_process, without_timings, write_campaign
from figure_checks import assert_readable
from matplotlib.colors import to_hex

from imdob._style import OKABE_ITO
from imdob.campaign import outputs, runner
from imdob.campaign.cases import case_at, case_scenario, draw, draws
from imdob.campaign.execute import ExecutionResult, Progress
from imdob.campaign.keys import (
    apply_values,
    parameter_keys,
    resolve_key,
    scenario_mapping,
)
from imdob.campaign.report import write_report
from imdob.campaign.spec import EXAMPLE, RandomAxis, load_campaign
from imdob.campaign.store import (
    RESULTS,
    Column,
    Table,
    append_rows,
    inspect_folder,
    load_table,
    read_rows,
    sort_results,
    start_folder,
)
from imdob.campaign.summary import summarize
from imdob.cli import main
from imdob.errors import InputError
from imdob.scenario.model import load_scenario, scenario_from_mapping
from imdob.scenario.toml_text import scenario_toml


# ---------------------------------------------------------------------------- keys
def test_scenario_mapping_round_trips_through_toml(tmp_path):
    user = write_campaign(
        tmp_path, "[observer.internal_model]\nmu = 30\nsigma = 0.01\n", "user.toml"
    )
    for scenario in (load_scenario(), load_scenario(user)):
        mapping = scenario_mapping(scenario)
        path = tmp_path / "again.toml"
        path.write_text(scenario_toml(mapping, "a comment"), encoding="utf-8")
        assert tomllib.loads(path.read_text()) == mapping
        assert load_scenario(path) == scenario


def test_short_names_and_the_closest_key():
    keys = parameter_keys(scenario_mapping(load_scenario()))
    assert resolve_key("t_final", keys, "axis") == "simulation.t_final"
    assert resolve_key("payload", keys, "axis") == "plant.actual.payload"
    with pytest.raises(InputError, match=r"'plant.nominal.m1', 'plant.actual.m1'"):
        resolve_key("m1", keys, "axis")
    with pytest.raises(InputError, match=r"closest: 'simulation.t_final'"):
        resolve_key("simulation.tfinal", keys, "axis")


def test_payload_is_a_point_mass_at_the_tip_of_link_2():
    mapping = scenario_mapping(load_scenario())
    before = mapping["plant"]["actual"]
    after = apply_values(mapping, {"plant.actual.payload": 0.7})["plant"]["actual"]
    m, l2 = 0.7, before["l2"]
    assert after["m2"] == pytest.approx(before["m2"] + m)
    assert after["m2"] * after["lc2"] == pytest.approx(before["m2"] * before["lc2"] + m * l2)
    about_joint = before["I2"] + before["m2"] * before["lc2"] ** 2 + m * l2**2
    assert after["I2"] + after["m2"] * after["lc2"] ** 2 == pytest.approx(about_joint)
    assert apply_values(mapping, {"plant.actual.payload": 0.0}) == mapping


def test_frequency_scale_moves_the_disturbance_not_the_internal_model():
    mapping = scenario_mapping(load_scenario())
    changed = apply_values(mapping, {"disturbance.frequency_scale": 1.05})
    frequencies = [s["frequency"] for s in changed["disturbance"][1]["sinusoids"]]
    assert frequencies == pytest.approx([2.1, 3.15, 5.25])
    assert changed["observer"]["internal_model"]["frequencies"] == [0.0, 2.0, 3.0, 5.0]


def test_a_mapping_with_a_dob_table_and_per_joint_mu_round_trips(tmp_path):
    text = "[observer.internal_model]\nmu = [30, 60]\n[observer.dob]\nomega_q = 200\n"
    scenario = load_scenario(write_campaign(tmp_path, text, "user.toml"))
    mapping = scenario_mapping(scenario)
    assert mapping["observer"]["internal_model"]["mu"] == [30.0, 60.0]  # the file's values
    assert mapping["observer"]["dob"]["omega_q"] == 200.0
    assert "mu" not in mapping["controller"] and "chen_c" not in mapping["controller"]
    assert scenario_from_mapping(mapping) == scenario
    keys = parameter_keys(mapping)
    assert keys["observer.internal_model.mu[1]"] == "number"
    assert resolve_key("omega_q", keys, "axis") == "observer.dob.omega_q"
    assert resolve_key("c", keys, "axis") == "observer.chen.c"


def test_old_axis_names_give_the_cases_of_the_new_with_one_note(tmp_path):
    new = '[grid]\n"observer.internal_model.sigma" = [0.1, 0.03]\n"observer.chen.c" = [100, 300]\n'
    old = '[grid]\n"controller.sigma" = [0.1, 0.03]\n"controller.chen_c" = [100, 300]\n'
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the new names: no note
        by_new = load_campaign(write_campaign(tmp_path, new, "new.toml"))
    with pytest.warns(FutureWarning) as notes:
        by_old = load_campaign(write_campaign(tmp_path, old, "old.toml"))
    assert [str(n.message) for n in notes] == [
        f"grid axis: controller.{o} is deprecated; write it as observer.{n} (read as such; the "
        "old spelling goes in the next release)"
        for o, n in (("sigma", "internal_model.sigma"), ("chen_c", "chen.c"))
    ]
    assert by_old.axis_keys == ("observer.internal_model.sigma", "observer.chen.c")
    assert by_old.fingerprint == by_new.fingerprint
    for i in range(by_new.cases):
        assert case_at(by_old, i) == case_at(by_new, i)
    last = case_scenario(by_old, case_at(by_old, 3))
    assert (last.observer("proposed").sigma, last.observer("chen").c) == (0.03, 300.0)
    names = [c.name for c in runner.columns(by_old)]
    assert "observer.internal_model.sigma" in names and "observer.chen.c" in names
    assert not [n for n in names if n.startswith("controller.")]


def test_an_old_indexed_or_short_name_is_read_as_the_new_one(tmp_path):
    keys = parameter_keys(scenario_mapping(load_scenario()))
    with pytest.warns(FutureWarning, match=r"write it as observer.internal_model.frequencies\[1\]"):
        assert resolve_key("controller.frequencies[1]", keys, "axis") == (
            "observer.internal_model.frequencies[1]"
        )
    with pytest.warns(FutureWarning, match="chen_c is deprecated; write it as observer.chen.c"):
        assert resolve_key("chen_c", keys, "axis") == "observer.chen.c"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the same short name in both spellings: no note
        assert resolve_key("sigma", keys, "axis") == "observer.internal_model.sigma"


def test_the_observers_a_campaign_runs_have_their_keys(tmp_path):
    dob = load_campaign(
        write_campaign(tmp_path, 'controllers = ["dob"]\n[grid]\nomega_q = [200, 400]\n')
    )
    assert dob.axis_keys == ("observer.dob.omega_q",)
    assert case_scenario(dob, case_at(dob, 1)).observer("dob").omega_q == 400.0
    with pytest.raises(InputError, match=r"must name a scenario key .*, got 'omega_q'$"):
        load_campaign(write_campaign(tmp_path, "[grid]\nomega_q = [200, 400]\n"))  # no dob
    both = 'controllers = ["dob", "eso"]\n[grid]\norder = [1, 2]\n'
    with pytest.raises(InputError, match=r"one of 'observer.dob.order', 'observer.eso.order'"):
        load_campaign(write_campaign(tmp_path, both))


# ---------------------------------------------------------------------------- file and cases
def test_cases_grid_first_axis_slowest_then_draws(tmp_path):
    c = load_campaign(write_campaign(tmp_path))
    assert (c.shape, c.samples, c.cases) == ((2, 2), 3, 12)
    assert [a.key for a in c.random] == [
        "plant.actual.m1",
        "plant.actual.m2",
        "plant.actual.payload",
    ]
    case = case_at(c, 7)  # grid point 2 = (sigma 0.03, mu 20), draw 1
    assert (case.grid_point, case.sample) == (2, 1)
    assert case.parameters["observer.internal_model.sigma"] == 0.03
    assert case.parameters["observer.internal_model.mu"] == 20.0
    # the same draw at every grid point: differences over the grid are the design's
    assert case_at(c, 1).parameters["plant.actual.m1"] == case.parameters["plant.actual.m1"]
    assert 0.9 * 3.3 <= case.parameters["plant.actual.m1"] <= 1.1 * 3.3


def test_draws_depend_on_seed_sample_and_key_only():
    axis = RandomAxis("plant.actual.m2", "number", "normal", 1.5, 2.5, 0.0, mean=2.0, std=0.5)
    values = [draw(axis, 3, k) for k in range(400)]
    assert values == [draw(axis, 3, k) for k in range(400)]  # any order, any worker
    assert min(values) >= 1.5 and max(values) <= 2.5
    assert np.mean(values) == pytest.approx(2.0, abs=0.05)
    assert draw(axis, 4, 0) != draw(axis, 3, 0)
    other = dataclasses.replace(axis, key="plant.actual.m1")
    assert draw(other, 3, 0) != draw(axis, 3, 0)
    integers = RandomAxis("simulation.samples", "integer", "integers", 1001, 1003, 0.0)
    assert {draw(integers, 0, k) for k in range(60)} == {1001, 1002, 1003}
    log = RandomAxis("observer.internal_model.mu", "number", "loguniform", 10.0, 1000.0, 0.0)
    assert np.median([draw(log, 0, k) for k in range(400)]) == pytest.approx(100, rel=0.3)


def test_the_example_of_the_help_text_is_a_valid_campaign(tmp_path):
    c = load_campaign(write_campaign(tmp_path, EXAMPLE.replace("mine.toml", "short.toml")))
    assert (c.shape, c.samples, c.cases) == ((3, 5, 3), 20, 900)
    links = ["m1", "m2", "l1", "l2", "I1", "I2", "lc1", "lc2"]
    assert [a.key for a in c.random] == [f"plant.actual.{k}" for k in links] + [
        "plant.actual.payload",
        "disturbance.frequency_scale",
    ]
    assert c.grid[1].values == pytest.approx((20, 29.9, 44.7, 66.9, 100), rel=1e-3)


def test_adding_an_axis_keeps_the_other_draws(tmp_path):
    c = load_campaign(write_campaign(tmp_path))
    more = SMALL + '"controller.kp" = { distribution = "uniform", low = 40, high = 50 }\n'
    c2 = load_campaign(write_campaign(tmp_path, more, "more.toml"))
    for k in range(3):
        first, second = draws(c, k), draws(c2, k)
        assert {key: second[key] for key in first} == first


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "[grid]\nsigmma = [0.1]\n",
            "grid axis must name a scenario key as `imdob scenario` "
            "prints it (closest: 'observer.internal_model.sigma'), got 'sigmma'",
        ),
        ("[grids]\nsigma = [0.1]\n", "campaign key must be one of"),
        ("[grids]\nsigma = [0.1]\n", "(closest: 'grid'), got 'grids'"),
        (
            "[grid]\nsigma = []\n",
            "grid.observer.internal_model.sigma must have at least one value, got []",
        ),
        (
            "[grid]\nmu = { low = 100, high = 20, num = 3 }\n",
            "grid.observer.internal_model.mu must have low < high (an empty or reversed range), "
            "got low = 100.0",
        ),
        ("[grid]\nmu = { low = 20, high = 20, num = 3 }\n", "an empty or reversed range"),
        (
            "[grid]\nmu = { low = 20, high = 30 }\n",
            "grid.observer.internal_model.mu.num must be given",
        ),
        ("[grid]\nsigma = [0.1, 0.1]\n", "must not repeat a value"),
        (
            "[grid]\nsigma = [0.1, 1.5]\n",
            "grid.observer.internal_model.sigma = 1.5 breaks a scenario rule: "
            "observer.internal_model.sigma must be in (0, 1)",
        ),
        (
            '[random]\nmu = { distribution = "uniform" }\n',
            "random.mu.low must be given (a distribution needs bounds), got 'nothing'",
        ),
        (
            '[random]\nmu = { distribution = "normal", low = 10, high = 90 }\n',
            "random.mu.mean must be given for a normal distribution",
        ),
        (
            '[random]\nmu = { distribution = "cauchy", low = 1, high = 2 }\n',
            "random.mu.distribution must be one of uniform, loguniform, normal, integers",
        ),
        (
            '[random]\nmu = { distribution = "uniform", low = 9, high = 2 }\n',
            "random.mu must have low < high",
        ),
        (
            '[random]\n"plant.actul.*" = { distribution = "uniform", low = 1, high = 2 }\n',
            "random axis must match a number key (closest: ",
        ),
        (
            '[random]\nsamples = { distribution = "uniform", low = 1, high = 2 }\n',
            "use distribution = 'integers' on an integer key",
        ),
        ("samples = 3\n[grid]\nsigma = [0.1]\n", "samples must be 1 without [random] axes"),
        (
            'controllers = ["proposed", "smith"]\n',
            "controllers must hold only proposed, chen, dob, eso, ct",
        ),
        (
            "[grid]\nsigma = [0.1]\n[random]\nsigma = "
            '{ distribution = "uniform", low = 0.01, high = 0.1 }\n',
            "must be given once",
        ),
        (
            "[grid]\nmu = { low = 1, high = 100, num = 1001 }\n"
            "kp = { low = 1, high = 100, num = 1000 }\n",
            "campaign FILE must have at most 1000000 cases without --yes, got 1001000",
        ),
    ],
)
def test_bad_campaign_files_are_one_line_exit_2_and_nothing_written(
    tmp_path, capsys, text, message
):
    path = write_campaign(tmp_path, text)
    out = tmp_path / "out"
    assert main(["campaign", str(path), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1
    assert message in captured.err
    assert not out.exists()


def test_a_folder_with_foreign_files_is_refused_and_kept(tmp_path, capsys):
    path = write_campaign(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.md").write_text("my notes\n")
    assert main(["campaign", str(path), "--out", str(out)]) == 2
    assert "not hold 'report.md' unless a campaign wrote it" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["report.md"]
    assert (out / "report.md").read_text() == "my notes\n"
    (out / "report.md").unlink()
    (out / "x").write_text("")
    assert main(["campaign", str(path), "--out", str(out / "x")]) == 2
    assert "must be a directory, not a file" in capsys.readouterr().err


def test_without_dask_the_command_says_what_to_install(tmp_path):
    path = write_campaign(tmp_path)
    code = (
        "import sys; sys.modules['distributed'] = None; sys.modules['dask'] = None\n"
        "from imdob.cli import main\n"
        f"sys.exit(main(['campaign', {str(path)!r}, '--out', {str(tmp_path / 'out')!r}]))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == (
        "imdob: error: imdob campaign needs dask.distributed, which is not installed: "
        "pip install 'imdob[campaign]'\n"
    )
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------- rows
def test_rows_of_ok_failed_invalid_and_error_cases(tmp_path, monkeypatch):
    text = """
scenario = "short.toml"
outputs = ["simulation", "a_psi"]
[grid]
"plant.actual.payload" = [0, 30]
"observer.internal_model.frequencies[1]" = [2, 4]
"observer.internal_model.frequencies[2]" = [3, 4]
"""
    c = load_campaign(write_campaign(tmp_path, text))
    rows = runner.run_batch(c, range(c.cases))
    statuses = ["ok", "ok", "ok", "invalid", "failed", "failed", "failed", "invalid"]
    assert [r["status"] for r in rows] == statuses
    ok, invalid, failed = rows[0], rows[3], rows[4]
    assert "reason" not in ok and ok["rms_error_1"] > 0 and ok["sim_steps"] > 0
    assert ok["a_psi_hurwitz"] is True
    assert invalid["reason"] == (
        "scenario: observer.internal_model.frequencies must not repeat a frequency, got 4.0"
    )
    assert "rms_error_1" not in invalid
    assert failed["reason"].startswith("simulation: ") and 0 < failed["failed_at"] < 1
    assert failed["a_psi_hurwitz"] is False  # 30 kg at the tip: A_psi is not Hurwitz either

    def broken(scenario, controller):
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setitem(outputs.OUTCOMES, "a_psi", broken)
    row = runner.run_case(c, 0)
    assert row["status"] == "error"
    assert row["reason"] == "a_psi: LinAlgError: Singular matrix"
    assert row["rms_error_1"] == ok["rms_error_1"]  # the simulation's columns are kept


@pytest.mark.parametrize("style", ["raises", "returns"])
def test_both_ways_a_simulation_can_fail(monkeypatch, style):
    from imdob.errors import SimulationError

    def fake(scenario, kind):
        if style == "raises":
            raise SimulationError(0.25, "|e| + |e'| left the divergence bound")
        return SimpleNamespace(
            success=False, message="diverged at t = 0.25 s", t=np.linspace(0, 0.25, 26)
        )

    monkeypatch.setattr(outputs, "simulate", fake)
    outcome = outputs.simulation_outcome(load_scenario(), "proposed")
    assert outcome.status == "failed" and outcome.failed_at == 0.25
    assert "0.25" in outcome.reason or "divergence" in outcome.reason


# ---------------------------------------------------------------------------- results folder
def test_a_torn_last_line_is_dropped_on_resume(tmp_path):
    c = load_campaign(write_campaign(tmp_path))
    out = tmp_path / "out"
    results = run_in_process(c, out)
    cols = runner.columns(c)
    complete = results.read_text()
    lines = complete.splitlines(keepends=True)
    results.write_text("".join(lines[:6]) + lines[6][:40])  # five rows and a torn sixth
    (out / "campaign.json").write_text(
        json.dumps(
            {
                "kind": "imdob campaign",
                "fingerprint": c.fingerprint,
                "cases": c.cases,
                "columns": [[x.name, x.kind] for x in cols],
            }
        )
    )
    with pytest.raises(InputError, match=r"5 of 12 cases done; pass --resume"):
        inspect_folder(out, c.fingerprint, cols, resume=False)
    state = inspect_folder(out, c.fingerprint, cols, resume=True)
    assert state.done == frozenset(range(5)) and state.status_counts == {"ok": 5}
    start_folder(state, {}, cols)
    assert results.read_text() == "".join(lines[:6])
    append_rows(results, cols, runner.run_batch(c, [11, 5, 6, 7, 8, 9, 10]))
    sort_results(results, cols)
    assert without_timings(results.read_text()) == without_timings(complete)
    with pytest.raises(InputError, match="no other campaign's results"):
        inspect_folder(out, "0" * 64, cols, resume=True)
    results.write_text("".join(lines[:3]) + "7,junk\n" + "".join(lines[3:]))
    with pytest.raises(InputError, match="line 4 is not a row of this campaign"):
        read_rows(results, cols)


def test_cells_round_trip_exactly():
    for kind, value in (
        ("float", 0.1 + 0.2),
        ("float", -1e-300),
        ("int", 7),
        ("bool", False),
        ("str", 'a, "quoted"\nreason'),
    ):
        column = Column("x", kind)
        parsed = column.parse(column.format(value))
        assert parsed == (value if kind != "str" else 'a, "quoted" reason')
    assert Column("x", "float").format(float("nan")) == ""
    assert Column("x", "float").parse("") is None


# ---------------------------------------------------------------------------- summary, report
class _Links(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.external: list[str] = []
        self.images = 0

    def handle_starttag(self, tag, attrs):
        for name, value in attrs:
            if name in ("src", "href") and value and not value.startswith(("data:", "#")):
                self.external.append(value)
        self.images += tag == "img"


def test_summary_and_report(tmp_path):
    text = SMALL.replace(
        '"plant.actual.payload" = { distribution = "uniform", low = 0, high = 0.5 }',
        '"plant.actual.payload" = { distribution = "uniform", low = 0, high = 30 }',
    )
    c = load_campaign(write_campaign(tmp_path, text))
    out = tmp_path / "out"
    results = run_in_process(c, out)
    table = load_table(results, runner.columns(c))
    summary = summarize(c, table, out)
    assert summary.done == 12 and sum(summary.status_counts.values()) == 12
    assert summary.status_counts.get("failed", 0) > 0  # a heavy payload diverges
    rms = next(m for m in summary.maps if m.name == "rms_error")
    assert rms.values.shape == (2, 2) and rms.counts.sum() == summary.status_counts["ok"]
    finished = next(m for m in summary.stability if m.name == "finished")
    assert np.nansum(finished.values * 3) == summary.status_counts["ok"]
    assert {d.name for d in summary.distributions} >= {"rms_error", "a_psi_max_real"}
    worst = summary.worst[0]
    assert worst.command == (
        f"imdob simulate --scenario {out}/cases/case-{worst.case}.toml --controller proposed"
    )
    assert any(w.status == "failed" for w in summary.worst)
    execution = ExecutionResult(
        out, c.cases, c.cases, c.cases, summary.status_counts, 1.0, 1.5, 2, 3, "test"
    )
    files = write_report(c, summary, execution, command_line="imdob campaign x --out y")
    assert {"report.md", "report.html", "summary.json", RESULTS} <= set(files)
    assert all((out / f).is_file() for f in files)
    md = (out / "report.md").read_text()
    for heading in (
        "1. Campaign",
        "2. Error and sample period over the grid",
        "3. Stability regions",
        "4. Monte Carlo distributions",
        "5. Worst cases",
        "6. Reproducibility",
    ):
        assert f"## {heading}" in md
    links = _Links()
    links.feed((out / "report.html").read_text())
    assert links.external == [] and links.images == md.count("![")
    data = json.loads((out / "summary.json").read_text())
    assert data["worst_cases"][0]["case"] == worst.case
    # the worst case's scenario file runs the case as it ran in the campaign
    scenario = load_scenario(out / "cases" / f"case-{worst.case}.toml")
    row = next(r for r in read_rows(results, runner.columns(c)) if r["case"] == worst.case)
    again = outputs.simulation_outcome(scenario, "proposed")
    assert again.values["rms_error_1"] == row["rms_error_1"]
    # a second report removes the first one's stale case files, nothing else
    (out / "notes.txt").write_text("mine")
    stale = out / "cases" / "case-999.toml"
    stale.write_text("")
    write_report(c, summary, execution, previous=[*files, "cases/case-999.toml"])
    assert not stale.exists() and (out / "notes.txt").read_text() == "mine"


def test_grid_maps_are_medians_and_shares_per_cell(tmp_path):
    c = load_campaign(write_campaign(tmp_path))  # 2 x 2 grid, 3 draws: grid point = case // 3
    cols = runner.columns(c)
    error = [1.0, 3.0, 2.0, 4.0, None, 6.0, 7.0, 8.0, 9.0, 0.5, 0.25, 1.0]
    rows = [
        {
            "case": i,
            "grid_point": i // 3,
            "sample": i % 3,
            "controller": "proposed",
            "status": "ok" if e is not None else "failed",
            "rms_error_1": e,
            "rms_error_2": None if e is None else 0.0,
            "a_psi_hurwitz": i % 2 == 0,
        }
        for i, e in enumerate(error)
    ]
    values = [[r.get(col.name) for r in rows] for col in cols]
    summary = summarize(c, Table.from_values(cols, values), tmp_path)
    rms = next(m for m in summary.maps if m.name == "rms_error")
    # x: sigma (grid points 0, 1 | 2, 3 by mu): cell (mu j, sigma i) is grid point 2 i + j
    assert rms.values.tolist() == [[2.0, 8.0], [5.0, 0.5]]
    assert rms.counts.tolist() == [[3, 3], [2, 3]]
    finished = next(m for m in summary.stability if m.name == "finished")
    assert finished.values.tolist() == [[1.0, 1.0], [2 / 3, 1.0]]
    hurwitz = next(m for m in summary.stability if m.name == "a_psi_hurwitz")
    assert hurwitz.values.tolist() == [[2 / 3, 2 / 3], [1 / 3, 1 / 3]]


def _synthetic_summary(tmp_path, rms, ss):
    """The summary of SMALL's 12 cases with the given worst-joint rms and steady-state
    errors (``None``: the simulation failed)."""
    c = load_campaign(write_campaign(tmp_path))
    cols = runner.columns(c)
    rows = [
        {
            "case": i,
            "grid_point": i // 3,
            "sample": i % 3,
            "controller": "proposed",
            "status": "failed" if r is None else "ok",
            "reason": "simulation: diverged" if r is None else "",
            "rms_error_1": r,
            "rms_error_2": None if r is None else r / 2,
            "ss_max_error_1": None if s is None else s / 2,
            "ss_max_error_2": s,
            "a_psi_hurwitz": i % 2 == 0,
            "a_psi_max_real": -1.0 - i,
        }
        for i, (r, s) in enumerate(zip(rms, ss, strict=True))
    ]
    values = [[r.get(col.name) for r in rows] for col in cols]
    return c, summarize(c, Table.from_values(cols, values), tmp_path / "out")


def test_worst_cases_are_ranked_by_the_steady_state_error_and_say_so(tmp_path):
    """The rms error is the start-up transient's (nearly equal for every case): the ranking is
    by ``ss_max_error``, the max over the joints, named in the report and in summary.json."""
    rms = [0.02236, 0.02231, 0.02235, 0.02234, None, 0.02233, 0.02232, 0.02236, 0.02231] + [
        0.0223
    ] * 3
    ss = [1e-5, 9e-4, 2e-6, 5e-5, None, 3e-4, 1e-6, 2e-5, 7e-4, 1e-7, 1e-7, 1e-7]
    c, summary = _synthetic_summary(tmp_path, rms, ss)
    finished = [w for w in summary.worst if w.status == "ok"]
    assert [w.case for w in finished] == [1, 8, 5, 3, 7]  # by ss (joint 2), not by rms
    assert [w.value for w in finished] == [9e-4, 7e-4, 3e-4, 5e-5, 2e-5]
    assert {w.metric for w in summary.worst} == {"ss_max_error"}
    assert [w.case for w in summary.worst if w.status != "ok"] == [4]
    out = tmp_path / "out"
    execution = ExecutionResult(out, c.cases, c.cases, c.cases, summary.status_counts, 1.0)
    out.mkdir()
    write_report(c, summary, execution)
    md = (out / "report.md").read_text()
    worst_section = md[md.index("## 5. Worst cases") : md.index("## 6.")]
    assert "largest steady-state error (`ss_max_error`" in worst_section
    assert "| case | controller | status | `ss_max_error` [rad] | reason |" in worst_section
    data = json.loads((out / "summary.json").read_text())
    assert data["worst_cases_ranked_by"] == {
        "metric": "ss_max_error",
        "title": "steady-state error, worst joint [rad]",
    }
    assert [w["metric"] for w in data["worst_cases"]] == ["ss_max_error"] * 6


def _colours(fig) -> set[str]:
    """Every colour a figure's data is drawn in (lines, bars), as #rrggbb."""
    out = set()
    for ax in fig.axes:
        out |= {to_hex(line.get_color()) for line in ax.get_lines()}
        out |= {to_hex(patch.get_facecolor(), keep_alpha=False) for patch in ax.patches}
    return {c.upper() for c in out}


def test_campaign_figures_are_colour_blind_safe_and_readable(tmp_path):
    """Okabe-Ito colours: shares from vermillion to blue (no red/green), lines and bars from
    the palette; every figure passes the readability check (tick labels apart, no empty axes,
    one legend where it has lines to name)."""
    rms = [1e-3 * (i + 1) for i in range(12)]
    _, summary = _synthetic_summary(tmp_path, rms, [x / 10 for x in rms])
    palette = {v.upper() for v in OKABE_ITO.values()}
    assert summary.stability and summary.distributions and summary.maps
    for m in summary.stability:
        fig = m.plot()
        (image,) = fig.axes[0].get_images()
        cmap = image.get_cmap()
        assert to_hex(cmap(0.0)).upper() == OKABE_ITO["vermillion"]
        assert to_hex(cmap(1.0)).upper() == OKABE_ITO["blue"]
        samples = cmap(np.linspace(0, 1, 101))[:, :3]
        # no green: the green channel never leads both others (a red-to-green map would)
        assert not np.any((samples[:, 1] > samples[:, 0] + 0.05) & (samples[:, 1] > samples[:, 2]))
        assert_readable(fig, legends=0)
    for m in summary.maps:
        assert_readable(m.plot(), legends=0)
    for d in summary.distributions:
        fig = d.plot()
        assert _colours(fig) <= palette, _colours(fig) - palette
        assert_readable(fig, legends=1)


def test_the_campaign_extra_pins_bokeh_for_the_dashboard():
    text = (Path(__file__).parents[2] / "pyproject.toml").read_text(encoding="utf-8")
    extras = tomllib.loads(text)["project"]["optional-dependencies"]
    assert any(r.startswith("bokeh==") for r in extras["campaign"])
    assert any(r.startswith("dask[distributed]==") for r in extras["campaign"])


def test_progress_line():
    p = Progress(done=120, total=600, not_ok=3, elapsed=12.0, ran=100)
    assert p.line() == "120/600 cases (3 not ok), 8.33 cases/s, 12 s elapsed, ETA 58 s"
    assert Progress(600, 600, 0, 7300.0, 600).line().endswith("2 h 01 min elapsed")
