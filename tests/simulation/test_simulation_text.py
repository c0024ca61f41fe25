"""imdob.simulation.text: the text of ``imdob simulate`` is the typed run's.

The metrics, windows and solver counts are read from the :class:`SimulationResult` and looked
for on the line that names them; a run that did not finish and an arm with effort limits are
built with :func:`dataclasses.replace` (values no run gives), so a number from the wrong field
would not be found.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from imdob.scenario.model import load_scenario
from imdob.simulation.simulate import TorqueUse, simulate
from imdob.simulation.text import simulation_text, torque_use_text


@pytest.fixture(scope="module")
def runs():
    scenario = load_scenario().replace(t_final=1.0)
    return simulate(scenario, "chen"), simulate(scenario, "nominal")


def test_finished_run_quotes_its_metrics(runs):
    run, nominal = runs
    m = run.metrics(nominal)
    lines = simulation_text(run, nominal).splitlines()
    assert lines[0] == f"controller chen: {run.t.size} samples on [0, 1] s (scenario paper)"
    rms = ", ".join(f"{x:.4g}" for x in m.rms_error)
    assert lines[1] == f"  rms error [rad]            {rms}   ({m.windows['rms']})"
    ss = ", ".join(f"{x:.4g}" for x in m.ss_max_error)
    assert lines[2] == f"  max error, 2nd half [rad]  {ss}   ({m.windows['ss_max']})"
    diff = ", ".join(f"{x:.4g}" for x in m.rms_diff_nominal)
    assert lines[3] == f"  rms(q - q-bar) [rad]       {diff}"
    s = run.solver
    assert lines[4].endswith(f"{s.nsteps} steps, {s.nfev} f, {s.njev} J, {s.wall_seconds:.3f} s")
    assert "rms(q - q-bar)" not in simulation_text(run)  # no nominal run, no such line


def test_a_run_that_did_not_finish_has_no_metrics(runs):
    run, _ = runs
    failed = dataclasses.replace(
        run, t=run.t[:7], status=-2, message="diverged at t = 0.123 s: |q| > 100", t_failure=0.123
    )
    lines = simulation_text(failed).splitlines()
    assert lines[0] == "controller chen: DIVERGED at t = 0.123 s: |q| > 100 (scenario paper)"
    assert lines[1] == (
        "  no metrics: the run did not finish (samples computed: 7, on [0, 0.123] s of [0, 1] s)"
    )


def test_torque_use_text_per_joint():
    use = TorqueUse((12.34, 5.0, 2.0), (87.0, np.inf, 4.0))
    assert torque_use_text(use) == "12.3/87 (14 %), 5/-, 2/4 (50 %) N m"
