"""Running cases: one case is one row of the results table, whatever happens to it.

:func:`run_batch` is what a Dask task runs (:mod:`imdob.campaign.execute`): a few cases in a
row, so that short cases do not drown in scheduling. :func:`run_case` never raises for a case:

``ok``
    Every output finished.
``invalid``
    The case's values together break a scenario rule (each value on its own was checked when
    the campaign file was read); ``reason`` is the rule.
``failed``
    The simulation did not finish (divergence or solver failure); ``failed_at`` is the time.
``error``
    An analysis raised; ``reason`` names the output and the exception.

A worker that dies while running a case is ``lost`` (set by the executor). NumPy's
RuntimeWarnings (overflow in a diverging run) are not printed, as on the command line.
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Sequence
from typing import Any

from imdob.campaign.cases import Case, case_at, case_scenario
from imdob.campaign.keys import cell_text
from imdob.campaign.outputs import OUTCOMES, Outcome, output_columns
from imdob.campaign.spec import Campaign
from imdob.campaign.store import Column
from imdob.errors import InputError

#: Case statuses, in the order the report lists them.
STATUSES: tuple[str, ...] = ("ok", "failed", "invalid", "error", "lost")
#: Columns that hold wall times (they differ from run to run) end so.
TIMING_SUFFIX = "_seconds"
#: The column of a case's wall time.
WALL = f"wall{TIMING_SUFFIX}"


def columns(campaign: Campaign) -> tuple[Column, ...]:
    """Every column of the campaign's results table, in order.

    ``case``, ``grid_point``, ``sample``, ``controller``; one column per axis, named by its
    key; ``status``, ``reason``, ``failed_at``; each output's columns and its wall time
    ``<output>_seconds``; the case's wall time ``wall_seconds``.
    """
    out = [
        Column("case", "int", "case number"),
        Column("grid_point", "int", "grid point (first grid axis slowest)"),
        Column("sample", "int", "random draw"),
        Column("controller", "str", "a registered observer (proposed, chen, dob, eso, ...) or ct"),
    ]
    for axis in campaign.grid:
        numeric = all(isinstance(v, int | float) for v in axis.values)
        kind = {"integer": "int", "text": "str"}.get(axis.kind, "float" if numeric else "str")
        out.append(Column(axis.key, kind, "grid axis"))
    for axis in campaign.random:
        out.append(Column(axis.key, "int" if axis.kind == "integer" else "float", "random axis"))
    out += [
        Column("status", "str", " | ".join(STATUSES)),
        Column("reason", "str", "why the case is not ok"),
        Column("failed_at", "float", "simulation time of the failure [s]"),
    ]
    for output in campaign.outputs:
        out += output_columns(output, campaign.scenario.n)
        out.append(Column(f"{output}{TIMING_SUFFIX}", "float", f"wall time of {output} [s]"))
    out.append(Column(WALL, "float", "wall time of the case [s]"))
    return tuple(out)


def run_case(campaign: Campaign, index: int) -> dict[str, Any]:
    """Run case ``index`` and return its row (``{column: value}``; see the module docstring)."""
    start = time.perf_counter()
    case = case_at(campaign, index)
    row = _case_row(case, "ok")
    problems: list[tuple[str, Outcome]] = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            scenario = case_scenario(campaign, case)
        except InputError as exc:
            problems.append(("scenario", Outcome({}, "invalid", str(exc))))
        else:
            for output in campaign.outputs:
                started = time.perf_counter()
                try:
                    outcome = OUTCOMES[output](scenario, case.controller)
                except Exception as exc:  # a failed analysis is a row, never a lost campaign
                    outcome = Outcome({}, "error", f"{type(exc).__name__}: {exc}")
                row[f"{output}{TIMING_SUFFIX}"] = time.perf_counter() - started
                row.update(outcome.values)
                if outcome.status != "ok":
                    problems.append((output, outcome))
    if problems:
        row["status"] = problems[0][1].status
        row["reason"] = "; ".join(f"{name}: {o.reason}" for name, o in problems)
        row["failed_at"] = next((o.failed_at for _, o in problems if o.failed_at is not None), None)
    row[WALL] = time.perf_counter() - start
    return row


def run_batch(campaign: Campaign, indices: Sequence[int]) -> list[dict[str, Any]]:
    """Run cases one after the other: the body of one Dask task."""
    return [run_case(campaign, i) for i in indices]


def unfinished_row(campaign: Campaign, index: int, status: str, reason: str) -> dict[str, Any]:
    """The row of a case whose task never returned (its values, ``status``, no outputs)."""
    return {**_case_row(case_at(campaign, index), status), "reason": reason}


def _case_row(case: Case, status: str) -> dict[str, Any]:
    """Where the case sits, its axis values and its status."""
    return {
        "case": case.index,
        "grid_point": case.grid_point,
        "sample": case.sample,
        "controller": case.controller,
        **{k: cell_text(v) if isinstance(v, tuple) else v for k, v in case.values},
        "status": status,
    }


def ready() -> int:
    """The worker's process id; run on each worker first, so that the imports of the analyses
    happen before the first case is timed."""
    return os.getpid()
