"""What ``imdob design`` found: per observer its scans, finalists' runs and chosen design."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from matplotlib.axes import Axes
from matplotlib.figure import Figure

from imdob.design.evaluate import CONSTRAINTS, Evaluation
from imdob.observer import ChenObserver, InternalModelObserver, Observer
from imdob.scenario.design import DesignRequirements
from imdob.simulation.metrics import STATUSES


@dataclass(frozen=True)
class Run:
    """One confirming sampled-data run.

    Attributes
    ----------
    status : int
        :data:`~imdob.simulation.metrics.STATUSES` (0 finished).
    message : str
    ss_max_error : float
        Max ``|qd - q|`` over the second half of the horizon, worst joint [rad] (``inf`` if the
        run did not finish).
    peak_torque : tuple of float or None
        Max ``|tau|`` commanded per joint [N m].
    over_limit : int or None
        The first joint whose commanded torque exceeded its limit.
    seconds : float
        Wall time of the run.
    """

    status: int
    message: str
    ss_max_error: float
    peak_torque: tuple[float, ...] | None
    over_limit: int | None
    seconds: float

    @property
    def accepted(self) -> bool:
        """Finished, and within the torque limits."""
        return self.status == 0 and self.over_limit is None

    @property
    def text(self) -> str:
        """One phrase: the error, or why the run is rejected."""
        if self.status != 0:
            return f"{STATUSES[self.status]}: {self.message}"
        if self.over_limit is not None:
            return f"torque limit exceeded at joint {self.over_limit + 1}"
        return f"{self.ss_max_error:.3g} rad"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "status": self.status,
            "message": self.message,
            "ss_max_error": self.ss_max_error if math.isfinite(self.ss_max_error) else None,
            "peak_torque": None if self.peak_torque is None else list(self.peak_torque),
            "over_limit": self.over_limit,
            "accepted": self.accepted,
            "seconds": self.seconds,
        }


@dataclass(frozen=True)
class LineScan:
    """The points evaluated on one line, its best feasible point and what binds it."""

    observer: str
    shape: str
    points: tuple[Evaluation, ...]
    best: Evaluation | None
    binding: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "shape": self.shape,
            "points": [p.to_dict() for p in self.points],
            "best": None if self.best is None else self.best.to_dict(),
            "binding": self.binding,
        }


@dataclass(frozen=True)
class ObserverDesign:
    """One observer's search and its chosen design (``None`` with ``reason`` if none).

    ``undisturbed`` is the chosen design run without ``tau_d``: the part of the error that is
    the loop's own, not the disturbance's (the linear prediction leaves out the sampled
    tracking of the reference, an effect of order ``Ts``).
    """

    name: str
    scans: tuple[LineScan, ...]
    runs: tuple[tuple[Evaluation, Run], ...]
    chosen: Evaluation | None
    run: Run | None
    reason: str
    undisturbed: Run | None = None

    @property
    def binding(self) -> str:
        """The constraint that stops the chosen design's line."""
        if self.chosen is None:
            return self.reason
        scan = next(s for s in self.scans if self.chosen in s.points)
        return scan.binding

    def cells(self) -> tuple[str, str, str, str, str, str] | None:
        """Parameters, predicted, measured, measured without ``tau_d``, headroom and binding
        constraint as text (``None`` without a design)."""
        if self.chosen is None:
            return None
        c = self.chosen
        return (
            parameters_text(c.observer) if c.observer is not None else "-",
            f"{c.predicted_error:.3g} rad",
            self.run.text if self.run else "-",
            self.undisturbed.text if self.undisturbed else "-",
            f"{c.headroom:.2f}",
            self.binding,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "name": self.name,
            "chosen": None if self.chosen is None else self.chosen.to_dict(),
            "run": None if self.run is None else self.run.to_dict(),
            "undisturbed_run": None if self.undisturbed is None else self.undisturbed.to_dict(),
            "binding": self.binding,
            "reason": self.reason,
            "finalists": [{"candidate": p.to_dict(), "run": r.to_dict()} for p, r in self.runs],
            "lines": [s.to_dict() for s in self.scans],
        }


@dataclass(frozen=True)
class DesignResult:
    """Everything ``imdob design`` found (:func:`~imdob.design.search.design`).

    Attributes
    ----------
    scenario : str
        The scenario's name.
    requirements : DesignRequirements
    samples : tuple of str
        What each uncertainty sample is.
    residual_fit_error : float
        Relative rms the residual's phasors leave out (:mod:`imdob.design.samples`).
    computed_torque : Evaluation
        Computed torque alone judged the same way.
    computed_torque_run : Run
    observers : tuple of ObserverDesign
    certificate : dict
        Condition (15) for the chosen internal-model design: ``status`` (found / proved
        impossible / inconclusive / not checked) and ``meaning``.
    budget_hit : bool
        The time budget stopped the scan.
    seconds : float
    """

    scenario: str
    requirements: DesignRequirements
    samples: tuple[str, ...]
    residual_fit_error: float
    computed_torque: Evaluation
    computed_torque_run: Run
    observers: tuple[ObserverDesign, ...]
    certificate: dict[str, Any]
    budget_hit: bool
    seconds: float

    def observer(self, name: str) -> ObserverDesign:
        """One observer's design by name."""
        return next(d for d in self.observers if d.name == name)

    @property
    def success(self) -> bool:
        """Every searched observer has a design."""
        return all(d.chosen is not None for d in self.observers)

    def chosen_observers(self) -> tuple[Observer, ...]:
        """The chosen designs' observers."""
        return tuple(
            d.chosen.observer
            for d in self.observers
            if d.chosen is not None and d.chosen.observer is not None
        )

    def ratio(self, name: str, to: str = "chen") -> float | None:
        """Measured steady-state error of ``to`` over that of ``name`` (both chosen)."""
        a, b = self.observer(name).run, self.observer(to).run
        if a is None or b is None or not (a.accepted and b.accepted) or a.ss_max_error == 0:
            return None
        return b.ss_max_error / a.ss_max_error

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "scenario": self.scenario,
            "requirements": self.requirements.to_dict(),
            "constraints": CONSTRAINTS,
            "samples": list(self.samples),
            "residual_fit_error": self.residual_fit_error,
            "computed_torque": self.computed_torque.to_dict(),
            "computed_torque_run": self.computed_torque_run.to_dict(),
            "observers": {o.name: o.to_dict() for o in self.observers},
            "proposed_vs_chen": self.ratio("proposed")
            if {"proposed", "chen"} <= {o.name for o in self.observers}
            else None,
            "certificate": self.certificate,
            "budget_hit": self.budget_hit,
            "seconds": self.seconds,
            "success": self.success,
        }

    def plot(self, ax: Axes | None = None) -> Figure:
        """The trade-off: :func:`imdob.design.figures.design_tradeoff`."""
        from imdob.design.figures import design_tradeoff

        return design_tradeoff(self, ax=ax)


def parameters_text(observer: Observer) -> str:
    """The searched parameters of a design in one phrase."""
    if isinstance(observer, InternalModelObserver):
        poles = observer.alpha_poles or ()
        shape = "-1" if all(p == -1 for p in poles) else "Butterworth"
        mu = observer.mu if isinstance(observer.mu, tuple) else (observer.mu,)
        return (
            f"sigma = {observer.sigma:.4g}, alpha roots {shape}, mu = ["
            + ", ".join(f"{m:.3g}" for m in mu)
            + "]"
        )
    if isinstance(observer, ChenObserver):
        return f"c = {observer.c:.4g}"
    table = observer.to_table()
    return ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}"
                     for k, v in table.items())  # fmt: skip
