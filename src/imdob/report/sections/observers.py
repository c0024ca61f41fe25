"""Section "Observers compared": every registered observer side by side at the scenario's settings.

One row per observer (the registry's order) with what the other sections found for it: the
verdict of the coupled linear loop at ``q*`` and its admissible inertia scale (section 3), the
smallest gain and phase margins of the whole loop's loop-at-a-time rows, the notch depth of
``e / tau_d`` at each disturbance frequency, the steady-state error of the nonlinear run at the
scenario's settings (run here, one per observer) and the largest stable sample period of the
sampled loop (section 6). Computed torque alone is the last row, the baseline.
"""

from __future__ import annotations

from typing import Any

from imdob._display import bound_text, stability
from imdob.digital.analysis import DigitalAnalysis
from imdob.digital.controller import CT
from imdob.loop.analysis import LoopAnalysis
from imdob.loop.poles import InertiaScale
from imdob.report.document import Paragraph, Table
from imdob.report.sections.common import SectionOutput, fmt, opt
from imdob.scenario.model import Scenario
from imdob.simulation.reproduction import PaperReproduction
from imdob.simulation.simulate import SimulationResult, simulate


def observers_section(scenario: Scenario, context: dict[str, Any]) -> SectionOutput:
    """Build the section (module docstring) from the loop and digital analyses in ``context``.

    Parameters
    ----------
    scenario : Scenario
        The study.
    context : dict
        ``"loop"`` (:class:`~imdob.loop.analysis.LoopAnalysis`), ``"digital"``
        (:class:`~imdob.digital.analysis.DigitalAnalysis`) and ``"reproduction"`` (section 5's
        runs, reused where they are at the scenario's settings) from the earlier sections;
        receives every run of this section under ``"runs"`` (by controller), for the summary.

    Returns
    -------
    SectionOutput
    """
    loop: LoopAnalysis = context["loop"]
    digital: DigitalAnalysis | None = context.get("digital")
    options = context.get("simulate_options", {})
    runs = _earlier_runs(scenario, context.get("reproduction"))
    for o in scenario.observers:
        if o.name not in runs:
            runs[o.name] = simulate(scenario, o, **options)
    if CT not in runs:
        runs[CT] = simulate(scenario, CT, **options)
    frequencies = sorted({n.frequency for n in loop.notches})
    rows = []
    data: dict[str, Any] = {}
    for obs in scenario.observers:
        name = obs.name
        poles, scale = loop.poles[name], loop.scale[name]
        rows_l = loop.loop_rows(f"{name} L_full")
        gm = min((m.gain_margin for m in rows_l if m.gain_margin is not None), default=None)
        pm = min((m.phase_margin for m in rows_l if m.phase_margin is not None), default=None)
        notches = {n.frequency: n for n in loop.notches if n.observer == name}
        depth = [
            "0 (exact)" if notches[w].exact_zero else fmt(notches[w].magnitude)
            for w in frequencies
            if w in notches
        ]
        limit = None if digital is None else digital.limits[name].value
        run = runs[name]
        error = steady_state_error(run)
        rows.append(
            (
                obs.label,
                f"{stability(poles.stable, markdown=True)} ({fmt(poles.max_real)})",
                _scale(scale),
                bound_text(gm),
                bound_text(pm),
                ", ".join(depth),
                run.summary if error is None else fmt(error),
                opt(limit),
            )
        )
        data[name] = {
            "parameters": obs.to_table(),
            "stable": poles.stable,
            "max_real_pole": poles.max_real,
            "admissible_scale": scale.admissible,
            "gain_margin_min": gm,
            "phase_margin_min": pm,
            "notch_depths": {str(w): notches[w].magnitude for w in frequencies if w in notches},
            "ss_max_error": error,
            "run": run.summary,
            "sample_period_limit": limit,
        }
    ct_error = steady_state_error(runs[CT])
    rows.append(
        (
            "computed torque alone",
            "-",
            "-",
            "-",
            "-",
            "-",
            runs[CT].summary if ct_error is None else fmt(ct_error),
            opt(None if digital is None else digital.limits[CT].value),
        )
    )
    data[CT] = {"ss_max_error": ct_error, "run": runs[CT].summary}
    context["runs"] = runs
    rate = "" if digital is None else f" at {digital.settings.sample_rate:g} Hz"
    blocks = (
        Paragraph(
            "Every registered observer at this scenario's settings (parameters in section 1). "
            "The loop columns are from the closed-loop poles of the coupled arm linearised at "
            "q* (section 3); the margins are the smallest over the loop-at-a-time rows of the "
            "whole loop (L_full); the notch depths are the largest singular value of e/tau_d at "
            f"the disturbance frequencies {', '.join(fmt(w) for w in frequencies)} rad/s; the "
            "steady-state error is max |qd - q| over the second half of the nonlinear run, the "
            "largest over the joints; the sample-period limit is that of the sampled coupled "
            f"loop (section 6{rate})."
        ),
        Table(
            (
                "observer",
                "linear loop (max Re pole)",
                "admissible scale",
                "gain margin",
                "phase margin [deg]",
                "|e/tau_d| at the frequencies",
                "steady-state error [rad]",
                "sample-period limit [s]",
            ),
            tuple(rows),
            caption="Observers compared",
        ),
    )
    return SectionOutput(blocks, data, {})


def steady_state_error(run: SimulationResult) -> float | None:
    """The largest steady-state error over the joints of a finished run, else ``None``."""
    return max(run.metrics().ss_max_error) if run.success else None


def _scale(scale: InertiaScale) -> str:
    """The admissible scale: a bound, ``>= s_max`` when every tested scale was stable."""
    if scale.admissible is None:
        return "none (not even s = 0)"
    if scale.inadmissible is None:
        return f">= {fmt(scale.s_max)} (every scale tested)"
    return f"< {fmt(scale.admissible)}"


def _earlier_runs(scenario: Scenario, rep: PaperReproduction | None) -> dict[str, SimulationResult]:
    """The runs section 5 made at this scenario's own settings (not run twice)."""
    if rep is None:
        return {}
    runs = {CT: rep.ct, "chen": rep.chen}
    sigma = scenario.internal_model_observer().sigma
    if sigma in rep.proposed:
        runs["proposed"] = rep.proposed[sigma]
    return runs
