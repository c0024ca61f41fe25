"""Notebook display of results: short repr, HTML table with the verdict first, to_pandas.

The repr of a result was its dataclass repr (900 000 characters for a loop analysis); now it
is a few lines naming the result and its verdict. The verdicts are checked against facts
derived here from the stored data (the poles' real parts, the run's status code) or stated
by the paper scenario's README (sigma = 0.001 is unstable at 1 kHz); the pandas tables
against the result's arrays, value for value (no arithmetic between them: exact equality).
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest

import imdob
from imdob._display import MAX_ROWS, VERDICT_WIDTH, WIDTH, Displayed, data_frame, text
from imdob.digital.analysis import digital_analysis
from imdob.digital.simulate import simulate_digital
from imdob.digital.tradeoff import sigma_sweep
from imdob.loop.analysis import loop_analysis
from imdob.scenario.digital import DigitalSettings

pd = pytest.importorskip("pandas", reason="to_pandas needs pandas (the test extra has it)")

#: A repr is a title, at most MAX_ROWS rows and a "more" line; a row is a label (under 50
#: characters here) and a value cut to WIDTH (VERDICT_WIDTH for the first row).
MAX_LINES = MAX_ROWS + 2
MAX_CHARS = 50 + VERDICT_WIDTH + MAX_ROWS * (50 + WIDTH)


class _Toy(Displayed):
    def __init__(self, rows: int) -> None:
        self.rows = rows

    def _display(self):
        return "a <toy> & more", [(f"row <{k}>", k / 3) for k in range(self.rows)]


# ------------------------------------------------------------------------------ formatting
def test_text_formats_each_kind_of_value_on_one_short_line():
    assert text(None) == "-"
    assert (text(True), text(np.bool_(False))) == ("yes", "no")
    assert text(np.float64(0.000123456)) == "0.0001235"
    assert text(np.int64(7)) == "7"
    assert text({"proposed": 1.5, "chen": None}) == "proposed 1.5, chen -"
    assert text(np.array([1.0, 2.0])) == "(1, 2)"
    assert text(np.zeros((3, 4))) == "array of shape (3, 4)"
    cut = text("x" * 500)
    assert len(cut) == WIDTH and cut.endswith("...")
    assert len(text("y" * 500, row=0)) == VERDICT_WIDTH
    assert text("two\nlines") == "two lines"


def test_repr_lists_at_most_max_rows_and_says_how_many_more():
    lines = repr(_Toy(MAX_ROWS + 5)).splitlines()
    assert lines[0] == "<_Toy: a <toy> & more>"
    assert len(lines) == MAX_ROWS + 2
    assert lines[1] == "  row <0>: 0"
    assert lines[-1] == "  ... 5 more (to_dict() has everything)"


def test_html_escapes_and_puts_the_first_row_in_bold():
    page = _Toy(3)._repr_html_()
    assert page.startswith("<table>") and page.endswith("</table>")
    assert "a &lt;toy&gt; &amp; more" in page
    assert "row &lt;0&gt;" in page and "<toy>" not in page
    assert page.count("<tr>") == 3
    assert '<td style="text-align:left"><b>0</b></td>' in page
    assert "<b>0.3333</b>" not in page  # only the verdict is bold


def test_to_pandas_without_pandas_is_one_line_naming_the_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # makes `import pandas` fail
    with pytest.raises(ImportError) as caught:
        data_frame({"x": [1.0]}, [0.0], "t [s]")
    message = str(caught.value)
    assert "\n" not in message and "pip install pandas" in message


# ------------------------------------------------------------------------------ results
@pytest.fixture(scope="module")
def results():
    """One result of each kind on the paper scenario (about 15 s in all)."""
    scenario = imdob.load_scenario()
    settings = DigitalSettings()  # 1 kHz, zero-order hold
    return {
        "loop": loop_analysis(scenario, time_domain=True),
        "run": imdob.simulate(controller="ct"),
        "digital": digital_analysis(scenario, settings),
        # the paper's sigma at 1 kHz: the README's example of a diverging digital run
        "digital_run": simulate_digital(scenario, settings, "proposed", t_final=0.2),
        "digital_dob": simulate_digital(scenario, settings, "dob", t_final=0.2),
        "sweep": sigma_sweep(scenario, settings, [0.2, 0.4], t_final=0.2),
        "poles": imdob.certify_poles(),
        "robust": imdob.robust_analysis(scenario, samples=6),
    }


def _reachable(value, found, depth=0):
    """Every object with ``to_dict`` inside a result (dataclass fields, dicts, sequences)."""
    if depth > 6 or id(value) in found:
        return
    if hasattr(value, "to_dict") and not isinstance(value, type):
        found[id(value)] = value
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            _reachable(getattr(value, f.name), found, depth + 1)
    elif isinstance(value, dict):
        for v in value.values():
            _reachable(v, found, depth + 1)
    elif isinstance(value, list | tuple):
        for v in value:
            _reachable(v, found, depth + 1)


def test_every_result_inside_has_a_bounded_repr(results):
    found: dict[int, object] = {}
    for result in results.values():
        _reachable(result, found)
    kinds = {type(v).__name__ for v in found.values()}
    assert {"LoopAnalysis", "Margins", "FrequencyResponses", "RobustResult"} <= kinds
    # a Scenario is input, shown field by field (1 400 characters for the paper's)
    too_long = {type(v).__name__: len(repr(v)) for v in found.values() if len(repr(v)) > 2000}
    assert not too_long
    for value in found.values():
        if isinstance(value, Displayed):
            lines = repr(value).splitlines()
            assert len(lines) <= MAX_LINES and len(repr(value)) <= MAX_CHARS
            assert lines[0].startswith(f"<{type(value).__name__}: ")


def test_loop_analysis_repr_states_each_observers_verdict_from_its_poles(results):
    analysis = results["loop"]
    shown = repr(analysis)
    verdict = shown.splitlines()[1]
    assert verdict.startswith("  verdict (closed-loop poles): ")
    for name, poles in analysis.poles.items():
        word = "stable" if np.max(poles.poles.real) < 0 else "UNSTABLE"
        assert f"{name} {word}" in verdict
    assert f"<b>{verdict.split(': ', 1)[1]}</b>" in analysis._repr_html_()


def test_run_reprs_state_the_outcome_first(results):
    run = results["run"]
    assert run.status == 0
    assert repr(run).splitlines()[1] == "  outcome: finished"
    # sigma = 0.001 at 1 kHz diverges (README: it needs 151 kHz)
    diverged = results["digital_run"]
    assert diverged.status == -2
    assert repr(diverged).splitlines()[1].startswith("  outcome: diverged at t = ")
    assert "ss max" not in repr(diverged)  # a run that did not finish has no metrics
    assert "1000 Hz" in repr(diverged).splitlines()[0]


def test_digital_analysis_repr_says_the_paper_sigma_is_unstable_at_1_khz(results):
    analysis = results["digital"]
    verdict = repr(analysis).splitlines()[1]
    assert "sigma = 0.001: UNSTABLE at 1000 Hz" in verdict
    assert "<b>" in analysis._repr_html_() and "UNSTABLE" in analysis._repr_html_()


def test_certificate_and_robust_reprs_state_their_verdicts(results):
    lines = repr(results["poles"]).splitlines()
    assert "frequencies 0, 2, 3, 5" in lines[0]
    assert lines[1] == "  verdict: verified: poles 0, 2*I, -2*I, 3*I, -3*I, 5*I, -5*I"
    robust = results["robust"]
    assert robust.search.status == "feasible" and robust.verification.margin <= 0
    assert repr(robust).splitlines()[1].startswith("  verdict (condition (15)): certified")
    assert repr(robust.scale).splitlines()[1].startswith("  verdict: a common P_psi exists")


# ------------------------------------------------------------------------------ pandas
@pytest.mark.parametrize(
    ("key", "names"),
    [
        ("run", ("q", "dq", "qd", "e", "tau", "tau_d")),
        ("digital_dob", ("q", "dq", "qd", "e", "tau", "u", "tau_d")),
    ],
)
def test_run_to_pandas_has_one_column_per_array_and_joint(results, key, names):
    run = results[key]
    frame = run.to_pandas()
    n = run.q.shape[0]
    assert list(frame.columns) == [f"{name}{i + 1}" for name in names for i in range(n)]
    assert frame.index.name == "t [s]"
    assert np.array_equal(frame.index.to_numpy(), run.t)
    for name in names:
        for i in range(n):
            assert np.array_equal(frame[f"{name}{i + 1}"].to_numpy(), getattr(run, name)[i])


def test_frequency_responses_to_pandas_keeps_every_entry_of_every_map(results):
    responses = results["loop"].responses
    frame = results["loop"].to_pandas()
    assert frame.columns.names == ["observer", "map", "out", "in"]
    assert np.array_equal(frame.index.to_numpy(), responses.omega)
    n = responses.n
    maps = sum(len(m) for m in responses.data.values()) + 1  # + computed torque's e/tau_d
    assert frame.shape == (responses.omega.size, maps * n * n)
    for name in ("e/tau_d", "L", "S_full"):
        values = responses.data["chen"][name]
        assert np.array_equal(frame[("chen", name, 2, 1)].to_numpy(), values[:, 1, 0])
    ct = frame[("ct", "e/tau_d", 1, 2)].to_numpy()
    assert np.array_equal(ct, responses.computed_torque[:, 0, 1])


def test_time_response_and_curves_to_pandas(results):
    analysis = results["loop"]
    response = analysis.time_responses["proposed"]
    frame = response.to_pandas()
    assert list(frame.columns) == ["e1", "e2", "e_nominal1", "e_nominal2"]
    assert np.array_equal(frame["e_nominal2"].to_numpy(), response.e_nominal[1])
    curve = analysis.curve.to_pandas()
    assert np.array_equal(curve.index.to_numpy(), analysis.curve.mu_over_m_bar)
    assert np.array_equal(curve["limit_eig"].to_numpy(), analysis.curve.limit_eig)
    limits = results["digital"].curves
    table = limits.to_pandas()
    assert np.array_equal(table.index.to_numpy(), np.array(limits.sigmas))
    for method, delay, values in limits.curves:
        expected = np.array([np.nan if v is None else v for v in values], dtype=float)
        column = table[f"{method} delay {delay}"].to_numpy(dtype=float)
        assert np.array_equal(column, expected, equal_nan=True)


def test_sigma_sweep_to_pandas_has_one_row_per_run(results):
    sweep = results["sweep"]
    frame = sweep.to_pandas()
    assert frame.index.names == ["observer", "sigma"]
    assert len(frame) == len(sweep.points)
    for point, (index, row) in zip(sweep.points, frame.iterrows(), strict=True):
        assert index == (point.observer, point.sigma)
        assert row["outcome"] == point.outcome
        if point.ss_max_error is None:
            assert np.isnan(row["ss_max_error1"])
        else:
            assert row["ss_max_error2"] == point.ss_max_error[1]
