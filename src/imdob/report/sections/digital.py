"""Section "Digital implementation" of the report: the studies of :mod:`imdob.digital`.

The scenario's ``[digital]`` table, or a 1 kHz zero-order-hold default for a scenario without
one (the paper's controller is continuous-time, and the section says so): stability limits of
the sampled loop for every registered observer and computed torque, a check of the prediction
by the nonlinear sampled-data simulation (any arm, over at most :data:`VERIFY_SAMPLES`
samples), the sigma trade-off (the observers with a sigma pairing,
:data:`~imdob.digital.tradeoff.PAIRINGS`) and the frequency-mismatch study (every observer).
The last two run when their estimated cost -- runs x samples x the seconds per sample measured
in the check -- is within :data:`STUDY_BUDGET`: always for the paper's 2-link arm (about 3 s at
1 kHz), rarely for a URDF arm (a 6-joint arm costs about ten times more per sample, and the
rates where it is stable are ten times higher); otherwise the text says what was skipped, why,
and the ``imdob digital`` command of each run. Figures are ``figures/digital_*.png``.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

from imdob.digital import figures
from imdob.digital.analysis import DigitalAnalysis, describe, digital_analysis, scenario_settings
from imdob.digital.linear import sample_period_limit, with_sigma
from imdob.digital.simulate import MAX_STEP, simulate_digital
from imdob.digital.text import period_text
from imdob.digital.tradeoff import (
    DEFAULT_MISMATCHES,
    PAIRINGS,
    MismatchStudy,
    SigmaSweep,
    mismatch_study,
    sigma_sweep,
    sweep_sigmas,
)
from imdob.loop.linear import LinearLoop
from imdob.observer import OBSERVERS
from imdob.observer.internal_model import gains_text
from imdob.report.document import Code, Image, Paragraph, Table
from imdob.report.sections.common import SectionOutput
from imdob.scenario.digital import TOML_EXAMPLE, DigitalSettings
from imdob.scenario.model import Scenario

#: ``sigma`` of the simulated studies when the scenario's is unstable at the rate, in units of
#: ``sigma_min`` (rounded up to two significant digits).
DESIGN_MARGIN = 1.5
#: Most samples of a verification run (its horizon is cut to this many sample periods).
VERIFY_SAMPLES = 10_000
#: The sigma sweep and the mismatch study run when their estimated cost is at most this [s].
STUDY_BUDGET = 30.0


def design_sigma(analysis: DigitalAnalysis) -> float | None:
    """The scenario's ``sigma`` if it is stable at the rate, else ``1.5 sigma_min`` rounded up
    to two digits; ``None`` when no ``sigma`` is stable.

    Parameters
    ----------
    analysis : DigitalAnalysis

    Returns
    -------
    float or None
    """
    if analysis.stable():
        return analysis.sigma
    low = analysis.sigma_min.value
    if low is None:
        return None
    value = DESIGN_MARGIN * low
    unit = 10.0 ** (math.floor(math.log10(value)) - 1)
    return min(math.ceil(value / unit) * unit, 0.9)


def digital_section(
    scenario: Scenario,
    context: dict[str, Any] | None = None,
    settings: DigitalSettings | None = None,
) -> SectionOutput:
    """Build the section (module docstring): about 5 s for the paper scenario at 1 kHz.

    Parameters
    ----------
    scenario : Scenario
        The study.
    context : dict, optional
        The report's shared context (not used by this section).
    settings : DigitalSettings, optional
        Default: the scenario's ``[digital]`` table, or 1 kHz defaults (said in the text).

    Returns
    -------
    SectionOutput
    """
    notes: tuple[str, ...] = ()
    if settings is None:
        settings, notes = scenario_settings(scenario)
    analysis = digital_analysis(scenario, settings, notes=notes)
    if context is not None:
        context["digital"] = analysis
    sigma = design_sigma(analysis)
    blocks: list[Any] = [Paragraph(_intro(analysis))]
    blocks += _stability_blocks(analysis)
    data: dict[str, Any] = {"analysis": analysis.to_dict(), "design_sigma": sigma}
    out = {"digital_limits": figures.plot_limit_curves(analysis.curves)}  # type: ignore[arg-type]
    blocks.append(
        Image(
            "figures/digital_limits.png",
            "Sample rate each sigma needs (1 / sample_period_limit), coupled arm at q*, per "
            "discretization and delay; the horizontal line is this rate.",
        )
    )
    if sigma is None:
        blocks.append(Paragraph("No sigma is stable at this rate: nothing to simulate."))
        return SectionOutput(tuple(blocks), data, out)
    check = _verification(scenario, settings, sigma)
    data["verification"] = check
    text = _verification_text(check, sigma, analysis, scenario.t_final)
    sigmas = sweep_sigmas(analysis.sigma_min)
    cost = _study_cost(scenario, settings, check, len(sigmas))
    data["study_cost"] = cost
    if cost["seconds"] is not None and cost["seconds"] > STUDY_BUDGET:
        blocks += [Paragraph(text), Paragraph(_skipped_text(scenario, settings, sigma, cost))]
    else:
        blocks.append(Paragraph(text + " The simulated studies below use this sigma."))
        sweep = sigma_sweep(scenario, settings, sigmas)
        data["sweep"] = sweep.to_dict()
        out["digital_sweep"] = figures.sweep_figure(sweep)
        blocks += _sweep_blocks(sweep)
        study = mismatch_study(scenario, settings, sigma)
        data["mismatch"] = study.to_dict()
        out["digital_mismatch"] = figures.mismatch_figure(study)
        blocks += _mismatch_blocks(study)
    blocks += [
        Paragraph(
            "Every setting is a key of the scenario's `[digital]` table (defaults shown); "
            "`imdob digital --help` has the same as options, and `imdob digital --json` "
            "gives `sample_period_limit` and `sigma_min` for any of them."
        ),
        Code(TOML_EXAMPLE, "toml"),
    ]
    return SectionOutput(tuple(blocks), data, out)


def _sensor_text(s: DigitalSettings) -> str:
    if s.exact_sensors:
        return "exact q and q'"
    parts = [
        f"encoder quantum {s.encoder_resolution:.3g} rad" if s.encoder_resolution else "",
        "q' by backward difference" if s.velocity == "difference" else "exact q'",
        f"{s.velocity_cutoff:g} Hz velocity low-pass" if s.velocity_cutoff else "",
        f"noise {s.angle_noise:.3g} rad" if s.angle_noise else "",
        f"noise {s.velocity_noise:.3g} rad/s on q'" if s.velocity_noise else "",
    ]
    return ", ".join(p for p in parts if p)


def _intro(a: DigitalAnalysis) -> str:
    s = a.settings
    limits = (
        "torque limits " + ", ".join(f"{v:g}" for v in s.torque_limits) + " N m"
        if s.torque_limits
        else "no torque limits"
    )
    notes = " ".join(a.notes)
    return (
        f"{notes + ' ' if notes else ''}The controller samples at **{s.sample_rate:g} Hz** "
        f"(Ts = {s.sample_period:.3g} s), discretized by `{s.method}`, computation delay "
        f"{s.delay}, {_sensor_text(s)}, {limits}; the torque is held over each sample. The "
        "proposed controller is discretized as its two blocks of Fig. 1: the zeta filter and "
        "the internal-model controller C(s) = 1/(1 - Q_chi), whose zoh equivalent keeps the "
        "internal-model poles exactly at exp(+-j w_k Ts) (discretizing Q_chi alone would not). "
        "The linear results are for the arm linearised at q*; the simulations integrate the "
        f"nonlinear arm between samples with RK4 (steps of at most {MAX_STEP:g} s and 8 per "
        "period of the fastest reference or disturbance frequency; at 1 kHz a "
        "sample's step is within 2e-14 rad of DOP853 at rtol 1e-12, and a 10-s run within "
        "3e-12 rad of one with 16 steps per sample)."
    )


def _stability_blocks(a: DigitalAnalysis) -> list[Any]:
    rate = a.settings.sample_rate
    rows = tuple(
        (
            a.name(c),
            f"{a.spectral_radius[c]:.6g}",
            "yes" if a.stable(c) else "**no**",
            period_text(a.limits[c].value),
        )
        for c in a.limits
    )
    joint_rows = tuple(
        (f"joint {i + 1}", period_text(b.value)) for i, b in enumerate(a.joint_limits)
    )
    sm = a.sigma_min
    verdict = (
        f"At {rate:g} Hz the proposed loop is stable for sigma >= **{sm.value:.4g}**"
        if sm.value
        else f"At {rate:g} Hz: {sm.reason}"
    )
    limit = a.limits["proposed"].value
    needs = (
        f" the scenario's sigma = {a.sigma:g} needs {1 / limit:.3g} Hz or more." if limit else ""
    )
    out = [
        Table(
            ("controller", "spectral radius", "stable", "largest stable sample period"),
            rows,
            caption=f"Discrete closed loop at {rate:g} Hz, {a.label}",
        ),
        Paragraph(f"{verdict};{needs}"),
    ]
    if joint_rows:
        out.insert(
            1,
            Table(
                ("proposed, one joint alone", "largest stable sample period"),
                joint_rows,
                caption="Diagonal SISO loops (each joint with the other frozen): the coupled "
                "loop is limited by the smallest eigenvalue of M-bar, not by either joint",
            ),
        )
    return out


def _verification(scenario: Scenario, settings: DigitalSettings, sigma: float) -> dict[str, Any]:
    """The nonlinear arm at 0.8 and 1.25 times the predicted limit for ``sigma``, over the
    horizon or :data:`VERIFY_SAMPLES` sample periods, whichever is shorter."""
    loop = with_sigma(LinearLoop.from_scenario(scenario), sigma)
    limit = sample_period_limit(loop, settings).value
    out: dict[str, Any] = {"sigma": sigma, "sample_period_limit": limit, "runs": {}}
    if not limit:
        return out
    horizon = min(scenario.t_final, VERIFY_SAMPLES * 0.8 * limit)
    out["t_final"] = horizon
    for factor in (0.8, 1.25):
        run = simulate_digital(
            scenario,
            replace(settings, sample_period=factor * limit),
            "proposed",
            sigma=sigma,
            t_final=horizon,
        )
        out["runs"][str(factor)] = {
            "summary": run.summary,
            "message": run.message,
            "samples": int(run.t.size),
            "wall_seconds": run.wall_seconds,
            "path": run.path,
            **({} if run.engine is None else {"engine": run.engine}),
        }
    return out


def _verification_text(
    check: dict[str, Any], sigma: float, a: DigitalAnalysis, t_final: float
) -> str:
    runs = check["runs"]
    if not runs:
        return f"No period limit was found for sigma = {sigma:g} to check against a simulation."
    chosen = (
        f"sigma = {sigma:g} (the scenario's)"
        if sigma == a.sigma
        else f"sigma = {sigma:g} (the scenario's {a.sigma:g} is unstable at this rate: "
        f"{DESIGN_MARGIN:g} x sigma_min, rounded up)"
    )
    horizon = check["t_final"]
    span = (
        ""
        if horizon == t_final
        else f" (over {horizon:.3g} s, {VERIFY_SAMPLES} samples of the stable run, instead of "
        f"the scenario's {t_final:g} s)"
    )
    engine = runs["0.8"].get("engine")
    stepped = "" if engine is None else f" (the arm stepped by {engine}, not RK4)"
    return (
        f"Check on the nonlinear arm{stepped}, {chosen}: predicted limit "
        f"{check['sample_period_limit']:.4g} s; at 0.8 x the run {runs['0.8']['summary']}, "
        f"at 1.25 x it {runs['1.25']['message']}{span}."
    )


#: Seconds per sample the study budget assumes, by simulation path: fixed numbers (measured
#: on the shared 2-core machine: 10-25 us on the 2-link float path, 15-60 us per joint on the
#: generic one), so that what the report contains does not depend on the machine's load.
NOMINAL_SECONDS_PER_SAMPLE = {"two-link floats": 25e-6, "generic per joint": 40e-6}


def _study_cost(
    scenario: Scenario, settings: DigitalSettings, check: dict[str, Any], points: int
) -> dict[str, Any]:
    """Estimated seconds of the sigma sweep and the mismatch study at the rate of ``settings``:
    their runs times the samples of the horizon times :data:`NOMINAL_SECONDS_PER_SAMPLE` of the
    path the check ran on (``None`` without a check run)."""
    swept = sum(type(o) in PAIRINGS for o in scenario.observers)
    runs = points * swept * (1 if settings.exact_sensors else 2)
    runs += len(DEFAULT_MISMATCHES) * len(scenario.observers)
    samples = math.floor(scenario.t_final / settings.sample_period) + 1
    stable = check["runs"].get("0.8")
    per_sample = None
    if stable is not None:
        per_sample = NOMINAL_SECONDS_PER_SAMPLE["two-link floats"]
        if stable["path"] == "generic":
            per_sample = NOMINAL_SECONDS_PER_SAMPLE["generic per joint"] * scenario.n
    seconds = None if per_sample is None else runs * samples * per_sample
    return {"runs": runs, "samples": samples, "seconds_per_sample": per_sample, "seconds": seconds}


def _skipped_text(
    scenario: Scenario, settings: DigitalSettings, sigma: float, cost: dict[str, Any]
) -> str:
    source = "--scenario FILE" + (" (or --robot NAME)" if scenario.robot is not None else "")
    command = f"imdob digital --sample-rate {settings.sample_rate:g} --sigma S --simulate proposed"
    return (
        "The sigma trade-off and the frequency-mismatch study were skipped: their "
        f"{cost['runs']} runs of {cost['samples']} samples at about "
        f"{1e6 * cost['seconds_per_sample']:.0f} us per sample ({scenario.n} joints, "
        f"{NOMINAL_SECONDS_PER_SAMPLE['generic per joint'] * 1e6:.0f} us per joint as measured "
        f"on a 2-core machine) would take about {cost['seconds']:.0f} s, more than the "
        f"section's budget of {STUDY_BUDGET:g} s. Run any point of them with `{command}` and "
        f"{source} (or `--simulate chen --chen-c C` with C = mu / S, "
        f"mu = {gains_text(scenario.internal_model_observer().mu)}), adding "
        "`--frequency-mismatch M` for a mismatch and `--t-final T` for a shorter horizon; "
        f"the check's sigma is {sigma:g}."
    )


def _joints(values: tuple[float, ...] | None, digits: str = ".3g") -> str:
    return "-" if values is None else ", ".join(format(v, digits) for v in values)


def _sweep_blocks(sweep: SigmaSweep) -> list[Any]:
    rows = []
    for p in sweep.points:
        rows.append(
            (
                p.observer + (f" (c = {p.chen_c:.3g})" if p.chen_c else ""),
                f"{p.sigma:.3g}",
                "stable" if p.predicted_stable else "unstable",
                p.outcome if p.outcome == "finished" else p.message,
                _joints(p.ss_max_error),
                _joints(p.rms_torque),
                _joints(p.rms_torque_noise),
                _joints(p.peak_torque),
                "-" if p.saturated_share is None else f"{100 * p.saturated_share:.1f}",
            )
        )
    pairings = ", ".join(
        f"{OBSERVERS[name].label} at {note}" for name, note in sweep.notes.items() if note
    )
    bounds = "; ".join(f"{name} sigma >= {_boundary(b)}" for name, b in sweep.boundaries.items())
    unswept = [OBSERVERS[name].label for name in OBSERVERS.names if name not in sweep.notes]
    return [
        Paragraph(
            f"The trade-off at {sweep.settings.sample_rate:g} Hz: each sigma simulated on the "
            "nonlinear arm for every observer with a sigma pairing, the proposed one in sigma "
            f"itself{', ' + pairings if pairings else ''} (the same observer bandwidth). "
            "Torque noise is the rms difference of the applied torque to the same run with "
            f"exact sensors. Predicted stability boundaries: {bounds}."
            + (
                f" Not swept (no parameter paired with sigma): {', '.join(unswept)}; the "
                "stability table above and the mismatch study below have them."
                if unswept
                else ""
            )
        ),
        Table(
            (
                "observer",
                "sigma",
                "predicted",
                "run",
                "ss error [rad]",
                "rms torque [N m]",
                "torque noise [N m]",
                "peak torque [N m]",
                "saturated [%]",
            ),
            tuple(rows),
            caption="Sigma sweep (per joint; steady-state error = max |qd - q| over the "
            "second half)",
        ),
        Image(
            "figures/digital_sweep.png",
            "Sigma sweep: dotted lines are the predicted "
            "stability boundaries, crosses the runs that diverged",
        ),
    ]


def _boundary(b: Any) -> str:
    return f"{b.value:.4g}" if b.value else "(none found)"


def _mismatch_blocks(study: MismatchStudy) -> list[Any]:
    grid = list(study.grid)
    rows = []
    for i, m in enumerate(study.mismatches):
        k = min(range(len(grid)), key=lambda j: abs(grid[j] - m))
        depth = study.depth["proposed"][k]
        rows.append(
            (
                f"{100 * m:g}",
                ", ".join("unstable" if v is None else f"{v:.2e}" for v in depth),
                *(_optional(study.error[o.name][i]) for o in study.observers),
            )
        )
    freqs = ", ".join(f"{w:g}" for w in study.frequencies)
    return [
        Table(
            (
                "mismatch [%]",
                f"proposed ||e/tau_d|| at w = {freqs} (1 + m)",
                *(f"{describe(o)}: ss error [rad]" for o in study.observers),
            ),
            tuple(rows),
            caption=f"Frequency mismatch at sigma = {study.sigma:.3g}: every disturbance "
            "sinusoid at a model frequency runs at w_k (1 + m)",
        ),
        Image(
            "figures/digital_mismatch.png",
            "Notch depth and simulated steady-state error against the relative frequency mismatch",
        ),
    ]


def _optional(x: float | None) -> str:
    return "diverged" if x is None else f"{x:.3g}"
