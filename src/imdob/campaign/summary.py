"""What a finished campaign shows: maps over the grid, stability shares, distributions, worst cases.

:func:`summarize` reads the results table once and keeps frozen result objects; each one
draws itself (``plot(ax=None)``, through :mod:`imdob.campaign.figures`) and saves itself
(``to_dict()``). Nothing is recomputed for the pictures.

* :class:`GridMap` -- one statistic per cell of the first two grid axes, for one controller:
  the median over the cases in the cell (random draws, and the values of further grid axes,
  pooled) of an error, or the share of cases that pass a stability check.
* :class:`Distribution` -- one output over every case of a controller that has a value for
  it (a simulation that diverged has no error, but its ``A_psi`` has an eigenvalue), with its
  quantiles.
* :class:`WorstCase` -- a case to look at again, with its parameters, the scenario file that
  reproduces it and the ``imdob simulate`` command that runs it. The finished cases are ranked
  by :data:`WORST_METRIC`, the steady-state error of the worst joint: the rms error over the
  whole horizon is dominated by the start-up transient, which is nearly the same for every
  case.
"""

from __future__ import annotations

import re
import shlex
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure

from imdob._display import Display, Displayed, data_frame
from imdob._json import finite_or_none
from imdob.campaign import figures
from imdob.campaign.keys import cell_text
from imdob.campaign.runner import STATUSES
from imdob.campaign.spec import Campaign
from imdob.campaign.store import Table

if TYPE_CHECKING:
    import pandas as pd

#: A time in a failure reason (left out when reasons are counted).
_TIME = re.compile(r"\bt = [-+0-9.e]+ s\b")
#: Quantiles of :class:`Distribution`.
QUANTILES: tuple[float, ...] = (0.05, 0.25, 0.5, 0.75, 0.95)
#: Worst finished cases and first failed cases listed.
WORST = 5

#: Worst-joint metrics: name (of the per-joint columns ``<name>_<j>``) -> title.
_ERRORS: dict[str, str] = {
    "rms_error": "rms error, worst joint [rad]",
    "ss_max_error": "steady-state error, worst joint [rad]",
    "rms_diff_nominal": "rms of q - q-bar, worst joint [rad]",
}
#: The metric that ranks the finished cases in the worst-case list (a key of ``_ERRORS``).
WORST_METRIC = "ss_max_error"
#: Plain columns shown as distributions: column -> (title, log scale).
_PLAIN: dict[str, tuple[str, bool]] = {
    "gain_margin": ("gain margin of L", False),
    "phase_margin": ("phase margin of L [deg]", False),
    "inertia_margin": ("inertia margin: admissible / actual m / m-bar", False),
    "loop_max_real_pole": ("largest real part of the linear closed-loop poles [1/s]", False),
    "a_psi_max_real": ("max Re eig(A_psi) over the configuration set", False),
    "sample_period_limit": ("largest stable sample period [s]", True),
}
#: Metrics mapped over the grid: the errors and the sample-period limit.
_MAPPED = (*_ERRORS, "sample_period_limit")
#: Stability checks: name -> (title, column or None for "the simulation finished").
_CHECKS: dict[str, tuple[str, str | None]] = {
    "finished": ("share of simulations that finished", None),
    "a_psi_hurwitz": ("share with A_psi Hurwitz over the configuration set", "a_psi_hurwitz"),
    "loop_stable": ("share with a stable linearised loop", "loop_stable"),
}


@dataclass(frozen=True, eq=False, repr=False)
class GridMap(Displayed):
    """A statistic over the first two grid axes for one controller.

    Attributes
    ----------
    name, title : str
        Metric name and axis title.
    controller : str
        The controller whose cases the map covers.
    x_key, y_key : str or None
        First and second grid axis (``y_key`` is ``None`` with one grid axis).
    x_labels, y_labels : tuple of str
        Their values as text.
    values : ndarray, shape (len(y_labels) or 1, len(x_labels))
        The statistic per cell; NaN where no case has a value.
    counts : ndarray of int, same shape
        Cases behind each cell's value.
    share : bool
        A share in [0, 1] (stability) rather than a median.
    log : bool
        Colour on a log scale.
    pooled : tuple of str
        Grid axes beyond the second, pooled into the cells.
    """

    name: str
    title: str
    controller: str
    x_key: str
    y_key: str | None
    x_labels: tuple[str, ...]
    y_labels: tuple[str, ...]
    values: np.ndarray = field(repr=False)
    counts: np.ndarray = field(repr=False)
    share: bool = False
    log: bool = False
    pooled: tuple[str, ...] = ()

    @property
    def statistic(self) -> str:
        """What a cell holds, in words."""
        what = "share of the cases" if self.share else "median over the cases with a value"
        return what + (f" (pooled over {', '.join(self.pooled)})" if self.pooled else "")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (``None`` for empty cells)."""
        return {
            "name": self.name,
            "title": self.title,
            "controller": self.controller,
            "statistic": self.statistic,
            "x": {"key": self.x_key, "values": list(self.x_labels)},
            "y": None if self.y_key is None else {"key": self.y_key, "values": list(self.y_labels)},
            "values": [[finite_or_none(v) for v in row] for row in self.values],
            "counts": self.counts.astype(int).tolist(),
        }

    def to_pandas(self) -> pd.DataFrame:
        """The map as a :class:`pandas.DataFrame`: index the second grid axis' values (one row,
        named after the map, with one axis), columns the first's; NaN where no case has a value.
        """
        columns = {x: self.values[:, i] for i, x in enumerate(self.x_labels)}
        rows = self.y_labels if self.y_key is not None else (self.name,)
        frame = data_frame(columns, rows, self.y_key or "")
        frame.columns.name = self.x_key
        return frame

    def _display(self) -> Display:
        axes = self.x_key if self.y_key is None else f"{self.x_key} x {self.y_key}"
        return f"{self.title}, {self.controller}, over {axes}", [
            ("statistic", self.statistic),
            ("cells", self.values.shape),
            ("cases", int(self.counts.sum())),
        ]

    def plot(self, ax: Any = None) -> Figure:
        """The map as a heat map (:func:`imdob.campaign.figures.grid_map`)."""
        return figures.grid_map(self, ax)


@dataclass(frozen=True, eq=False)
class Distribution:
    """One output over the cases of one controller that have a value for it."""

    name: str
    title: str
    controller: str
    values: np.ndarray = field(repr=False)
    missing: int = 0
    log: bool = False

    @property
    def quantiles(self) -> dict[float, float]:
        """``{q: value}`` for :data:`QUANTILES`."""
        return {q: float(np.quantile(self.values, q)) for q in QUANTILES}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: count, extremes and quantiles."""
        return {
            "name": self.name,
            "title": self.title,
            "controller": self.controller,
            "count": int(self.values.size),
            "missing": self.missing,
            "min": float(self.values.min()),
            "max": float(self.values.max()),
            "quantiles": {f"{q:g}": v for q, v in self.quantiles.items()},
        }

    def plot(self, ax: Any = None) -> Figure:
        """Histogram with the quantiles marked (:func:`imdob.campaign.figures.distribution`)."""
        return figures.distribution(self, ax)


@dataclass(frozen=True)
class WorstCase:
    """A case worth running again, with everything needed to do so."""

    case: int
    controller: str
    status: str
    reason: str
    metric: str
    value: float | None
    parameters: dict[str, str]
    scenario_file: str
    command: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return dict(self.__dict__)


@dataclass(frozen=True, eq=False, repr=False)
class CampaignSummary(Displayed):
    """Everything the campaign report shows; see the module docstring."""

    name: str
    total: int
    done: int
    status_counts: dict[str, int]
    reasons: tuple[tuple[str, int], ...]
    maps: tuple[GridMap, ...]
    stability: tuple[GridMap, ...]
    distributions: tuple[Distribution, ...]
    worst: tuple[WorstCase, ...]

    def _display(self) -> Display:
        worst = self.worst[0] if self.worst else None
        return f"campaign {self.name}", [
            ("status", self.status_counts),
            ("done", f"{self.done} of {self.total} cases"),
            ("most frequent failure", self.reasons[0][0] if self.reasons else None),
            ("worst case", None if worst is None else f"case {worst.case}, {worst.controller}"),
            (
                "maps, stability maps, distributions",
                (len(self.maps), len(self.stability), len(self.distributions)),
            ),
        ]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (``summary.json``)."""
        return {
            "name": self.name,
            "cases": self.total,
            "done": self.done,
            "status_counts": dict(self.status_counts),
            "reasons": [{"reason": r, "cases": n} for r, n in self.reasons],
            "maps": [m.to_dict() for m in self.maps],
            "stability": [m.to_dict() for m in self.stability],
            "distributions": [d.to_dict() for d in self.distributions],
            "worst_cases_ranked_by": {"metric": WORST_METRIC, "title": _ERRORS[WORST_METRIC]},
            "worst_cases": [w.to_dict() for w in self.worst],
        }

    def plot(self) -> dict[str, Figure]:
        """Every figure, by file stem."""
        out = {f"map_{m.name}_{m.controller}": m.plot() for m in self.maps}
        out |= {f"stability_{m.name}_{m.controller}": m.plot() for m in self.stability}
        out |= {f"distribution_{d.name}_{d.controller}": d.plot() for d in self.distributions}
        return out


# ---------------------------------------------------------------------------- building
def summarize(campaign: Campaign, table: Table, out_dir: str | Path) -> CampaignSummary:
    """The summary of ``table`` (the results of ``campaign``, written in ``out_dir``).

    ``out_dir`` only goes into the worst cases' command lines
    (``imdob simulate --scenario OUT/cases/case-17.toml``).
    """
    status = table.column("status")
    counts = {s: int(np.sum(status == s)) for s in STATUSES if np.any(status == s)}
    reasons = [_TIME.sub("t = ... s", r) for r in table.column("reason")[status != "ok"]]
    unique, number = np.unique(np.array(reasons, dtype=str), return_counts=True)
    order = np.argsort(-number, kind="stable")[:WORST]
    controller = table.column("controller")
    metrics = _metrics(table)
    maps: list[GridMap] = []
    stability: list[GridMap] = []
    distributions: list[Distribution] = []
    for name in campaign.controllers:
        rows = controller == name  # a case has a value where its output finished
        for metric, (title, values, log) in metrics.items():
            finite = values[rows][np.isfinite(values[rows])]
            if not finite.size:
                continue
            if campaign.grid and metric in _MAPPED:
                maps.append(_grid_map(campaign, table, metric, title, name, values, rows, log=log))
            if campaign.random:
                missing = int(rows.sum() - finite.size)
                distributions.append(Distribution(metric, title, name, finite, missing, log))
        if campaign.grid:
            for check, (title, column) in _CHECKS.items():
                passed = (
                    (status == "ok").astype(float) if column is None else table.data.get(column)
                )
                if passed is None or not np.any(np.isfinite(passed[rows])):
                    continue
                stability.append(
                    _grid_map(campaign, table, check, title, name, passed, rows, share=True)
                )
    return CampaignSummary(
        name=campaign.name,
        total=campaign.cases,
        done=len(table),
        status_counts=counts,
        reasons=tuple((str(unique[i]), int(number[i])) for i in order),
        maps=tuple(maps),
        stability=tuple(stability),
        distributions=tuple(distributions),
        worst=_worst(campaign, table, metrics, Path(out_dir)),
    )


def _metrics(table: Table) -> dict[str, tuple[str, np.ndarray, bool]]:
    """``{name: (title, values per row, log)}`` of the metrics the table has."""
    out = {}
    names = {c.name for c in table.columns}
    for metric, title in _ERRORS.items():
        joints = sorted(n for n in names if n.startswith(metric + "_") and n[-1].isdigit())
        if joints:
            stack = np.vstack([table.column(j) for j in joints])
            worst = np.max(np.where(np.isnan(stack), -np.inf, stack), axis=0)
            out[metric] = (title, np.where(worst == -np.inf, np.nan, worst), True)
    derived = dict(table.data)
    if {"inertia_ratio", "inertia_ratio_limit"} <= names:
        derived["inertia_margin"] = table.column("inertia_ratio_limit") / table.column(
            "inertia_ratio"
        )
    for column, (title, log) in _PLAIN.items():
        if column in derived:
            out[column] = (title, derived[column], log)
    return out


def _grid_map(
    campaign: Campaign,
    table: Table,
    name: str,
    title: str,
    controller: str,
    values: np.ndarray,
    rows: np.ndarray,
    *,
    share: bool = False,
    log: bool = False,
) -> GridMap:
    """Median (or mean of a 0/1 check: the share) of ``values`` over ``rows`` per cell."""
    shape = campaign.shape
    nx, ny = shape[0], shape[1] if len(shape) > 1 else 1
    position = np.unravel_index(table.column("grid_point").astype(int), shape)
    cell = position[0] + (nx * position[1] if len(shape) > 1 else 0)
    keep = rows & np.isfinite(values)
    order = np.lexsort((values[keep], cell[keep]))  # by cell, then by value
    cell, v = cell[keep][order], values[keep][order]
    counts: np.ndarray = np.bincount(cell, minlength=nx * ny)
    cells: np.ndarray = np.full(nx * ny, np.nan)
    filled = counts > 0
    if share:
        cells[filled] = np.bincount(cell, weights=v, minlength=nx * ny)[filled] / counts[filled]
    else:  # the median of each cell's sorted run of values
        first = np.cumsum(counts) - counts
        low, high = first + (counts - 1) // 2, first + counts // 2
        cells[filled] = 0.5 * (v[low[filled]] + v[high[filled]])
    cells, counts = cells.reshape(ny, nx), counts.reshape(ny, nx)
    grid = campaign.grid
    return GridMap(
        name=name,
        title=title,
        controller=controller,
        x_key=grid[0].key,
        y_key=grid[1].key if len(grid) > 1 else None,
        x_labels=tuple(cell_text(v) for v in grid[0].values),
        y_labels=tuple(cell_text(v) for v in grid[1].values) if len(grid) > 1 else ("",),
        values=cells,
        counts=counts,
        share=share,
        log=log,
        pooled=tuple(a.key for a in grid[2:]),
    )


def _worst(
    campaign: Campaign,
    table: Table,
    metrics: dict[str, tuple[str, np.ndarray, bool]],
    out_dir: Path,
) -> tuple[WorstCase, ...]:
    """The finished cases with the largest :data:`WORST_METRIC`, then the first cases not ok."""
    status = table.column("status")
    error = metrics[WORST_METRIC][1] if WORST_METRIC in metrics else np.full(len(table), np.nan)
    finished = np.flatnonzero((status == "ok") & np.isfinite(error))
    picked = list(finished[np.argsort(-error[finished], kind="stable")][:WORST])
    picked += list(np.flatnonzero(status != "ok")[:WORST])
    out = []
    for i in picked:
        row = table.row(int(i))
        case = int(row["case"])
        file = out_dir / "cases" / f"case-{case}.toml"
        command = shlex.join(  # quoted: a path with spaces runs as printed
            ["imdob", "simulate", "--scenario", str(file), "--controller", row["controller"]]
        )
        out.append(
            WorstCase(
                case=case,
                controller=str(row["controller"]),
                status=str(row["status"]),
                reason=str(row["reason"]),
                metric=WORST_METRIC,
                value=finite_or_none(error[i]),
                parameters={k: cell_text(row[k]) for k in campaign.axis_keys},
                scenario_file=str(file),
                command=command,
            )
        )
    return tuple(out)


def quantile_rows(distributions: Sequence[Distribution]) -> list[tuple[str, ...]]:
    """Rows ``(output, controller, n, min, q05, q25, q50, q75, q95, max)`` for the report."""
    return [
        (
            d.title,
            d.controller,
            str(d.values.size),
            f"{d.values.min():.4g}",
            *(f"{v:.4g}" for v in d.quantiles.values()),
            f"{d.values.max():.4g}",
        )
        for d in distributions
    ]
