"""What a case computes, through the analyses' public functions: the one adapter to them.

Every call into :mod:`imdob.simulation`, :mod:`imdob.loop`, :mod:`imdob.robust`,
:mod:`imdob.digital`, :mod:`imdob.observer` and :mod:`imdob.controllers` that a campaign makes
is here, so a change in
their API is a change in this module only. Each output returns an :class:`Outcome`: its columns
(:data:`COLUMNS`), and a status with a reason when the case did not finish.

``simulation``
    The nonlinear closed loop (:func:`~imdob.simulation.simulate.simulate`) and its nominal
    twin: rms and steady-state errors per joint, rms of ``q - q-bar``, solver steps. A run that
    diverges or whose solver gives up is ``failed``, with the time and the reason, whether
    ``simulate`` raises :class:`~imdob.errors.SimulationError` or returns a result with
    ``success = False`` (its ``message`` is the reason, its last sample the time).
``loop``
    The linearised loop at ``q*`` (:func:`~imdob.loop.analysis.loop_analysis`): gain and phase
    margins of the case's observer, the admissible inertia ratio and the actual one (proposed
    controller), the largest real part of the closed-loop poles and the verdict.
``a_psi``
    ``max Re eig(A_psi)`` (eq. 14, :func:`~imdob.observer.fast_matrix.A_psi`) over the
    configuration set (:func:`~imdob.robust.sets.configuration_set`, 72 samples of ``q2``),
    where it is largest, and whether it is Hurwitz there (proposed controller).
``sample_period``
    The largest sample period at which the sampled controller keeps the linearised loop stable
    (:func:`~imdob.digital.linear.sample_period_limit`, the scenario's digital settings or
    the default ones), and whether a boundary was found.

Outputs that do not apply to a controller (margins of computed torque, ``A_psi`` of Chen's
observer) are empty.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from imdob.campaign.store import Column
from imdob.digital.linear import sample_period_limit
from imdob.errors import SimulationError
from imdob.loop.analysis import loop_analysis
from imdob.loop.linear import LinearLoop
from imdob.observer.fast_matrix import A_psi
from imdob.observer.internal_model import InternalModelObserver
from imdob.robust.sets import configuration_set
from imdob.scenario.model import Scenario
from imdob.simulation.simulate import simulate

#: Samples of ``q2`` in ``[0, pi]`` for the ``A_psi`` scan.
A_PSI_SAMPLES = 72
#: Points of :func:`loop_analysis`'s inertia-ratio curve: the fewest, since a case keeps none.
_CURVE_POINTS = 2


@dataclass(frozen=True)
class Outcome:
    """What one output of one case gave: column values, and a status unless ``"ok"``."""

    values: dict[str, Any] = field(default_factory=dict)
    status: str = "ok"
    reason: str = ""
    failed_at: float | None = None


def joint_columns(n: int) -> tuple[Column, ...]:
    """Columns of the ``simulation`` output for an ``n``-joint arm."""
    per_joint = (
        ("rms_error", "rms of qd - q over the horizon [rad]"),
        ("ss_max_error", "max |qd - q| over the second half [rad]"),
        ("rms_diff_nominal", "rms of q - q-bar against the nominal run [rad]"),
    )
    return (
        *(
            Column(f"{name}_{j + 1}", "float", f"joint {j + 1}: {text}")
            for name, text in per_joint
            for j in range(n)
        ),
        Column("sim_steps", "int", "solver steps"),
    )


#: Columns of the ``loop`` and ``a_psi`` outputs (``simulation``: :func:`joint_columns`).
COLUMNS: dict[str, tuple[Column, ...]] = {
    "loop": (
        Column("gain_margin", "float", "gain margin of L nearest to 1 (python-control)"),
        Column("phase_margin", "float", "smallest phase margin of L [deg]"),
        Column("inertia_ratio", "float", "largest actual m / m-bar at q* over the joints"),
        Column("inertia_ratio_limit", "float", "admissible m / m-bar (proposed)"),
        Column("loop_max_real_pole", "float", "largest real part of the closed-loop poles [1/s]"),
        Column("loop_stable", "bool", "the linearised closed loop is stable"),
        Column("loop_verdict", "str", "verdict on the linearised loop"),
    ),
    "a_psi": (
        Column("a_psi_max_real", "float", "max Re eig(A_psi) over the configuration set"),
        Column("a_psi_worst_q2", "float", "q2 where it is largest [rad]"),
        Column("a_psi_hurwitz", "bool", "A_psi is Hurwitz on every sample"),
    ),
    "sample_period": (
        Column("sample_period_limit", "float", "largest stable sample period [s]"),
        Column("sample_period_status", "str", "found | unstable | stable (over the scan)"),
    ),
}


def output_columns(output: str, n: int) -> tuple[Column, ...]:
    """The columns ``output`` fills, for an ``n``-joint arm."""
    return joint_columns(n) if output == "simulation" else COLUMNS[output]


# ---------------------------------------------------------------------------- outputs
def simulation_outcome(scenario: Scenario, controller: str) -> Outcome:
    """The closed-loop run and its nominal twin (module docstring)."""
    result, failure = _run(scenario, controller)
    if failure is not None:
        return failure
    nominal, failure = _run(scenario, "nominal")
    if failure is not None:
        return Outcome({}, failure.status, f"nominal run: {failure.reason}", failure.failed_at)
    metrics = result.metrics(nominal)
    values: dict[str, Any] = {"sim_steps": result.solver.nsteps}
    for name in ("rms_error", "ss_max_error", "rms_diff_nominal"):
        for j, v in enumerate(getattr(metrics, name)):
            values[f"{name}_{j + 1}"] = v
    return Outcome(values)


def _run(scenario: Scenario, kind: str) -> tuple[Any, Outcome | None]:
    """``(result, None)``, or ``(None, failed outcome)`` when the run did not finish."""
    try:
        result = simulate(scenario, kind)
    except SimulationError as exc:
        return None, Outcome({}, "failed", exc.reason, exc.t)
    if getattr(result, "success", True):
        return result, None
    t = float(result.t[-1]) if np.size(result.t) else None
    return None, Outcome({}, "failed", str(getattr(result, "message", "did not finish")), t)


def loop_outcome(scenario: Scenario, controller: str) -> Outcome:
    """Margins and stability of the linearised loop with the case's observer."""
    if controller == "ct":
        return Outcome()
    analysis = loop_analysis(scenario, curve_points=_CURVE_POINTS)
    margins = analysis.margins[f"{controller} L"]
    gains = np.array([m.gain_margin for m in margins])
    max_real = analysis.closed_loop_max_real[controller]
    values: dict[str, Any] = {
        "gain_margin": float(gains[np.argmin(np.abs(np.log(gains)))]),
        "phase_margin": float(min(m.phase_margin for m in margins)),
        "loop_max_real_pole": max_real,
        "loop_stable": bool(max_real < 0),
        "loop_verdict": "stable" if max_real < 0 else "unstable",
    }
    if _has_fast_matrix(scenario, controller):
        values["inertia_ratio"] = max(j.ratio for j in analysis.inertia)
        values["inertia_ratio_limit"] = analysis.inertia_ratio_limit
    return Outcome(values)


def a_psi_outcome(scenario: Scenario, controller: str) -> Outcome:
    """``max Re eig(A_psi)`` over the configuration set (the internal-model observer: the fast
    matrix (14) is its ``sigma -> 0`` limit; the other observers have no such matrix)."""
    if not _has_fast_matrix(scenario, controller):
        return Outcome()
    pairs = configuration_set(scenario, A_PSI_SAMPLES)
    observer = scenario.internal_model_observer(controller)
    A = A_psi(pairs.M, pairs.M_bar, observer.internal_model.alpha, observer.mu)
    max_real = np.linalg.eigvals(A).real.max(axis=1)
    worst = int(np.argmax(max_real))
    return Outcome(
        {
            "a_psi_max_real": float(max_real[worst]),
            "a_psi_worst_q2": float(pairs.where["q2"][worst]),
            "a_psi_hurwitz": bool(max_real.max() < 0),
        }
    )


def sample_period_outcome(scenario: Scenario, controller: str) -> Outcome:
    """The digital sample-period limit of the linearised loop at ``q*``."""
    boundary = sample_period_limit(
        LinearLoop.from_scenario(scenario), getattr(scenario, "digital", None), controller
    )
    return Outcome({"sample_period_limit": boundary.value, "sample_period_status": boundary.status})


def _has_fast_matrix(scenario: Scenario, controller: str) -> bool:
    """Whether the case's controller is the internal-model observer (``A_psi``, eq. 14)."""
    return controller != "ct" and isinstance(scenario.observer(controller), InternalModelObserver)


#: Output name -> function ``(scenario, controller) -> Outcome``.
OUTCOMES: dict[str, Callable[[Scenario, str], Outcome]] = {
    "simulation": simulation_outcome,
    "loop": loop_outcome,
    "a_psi": a_psi_outcome,
    "sample_period": sample_period_outcome,
}
