"""The design in words: the summary ``imdob design`` prints and the ``design.md`` it writes."""

from __future__ import annotations

from imdob.design.result import DesignResult

__all__ = ["design_markdown", "design_text"]


def design_text(result: DesignResult) -> str:
    """What ``imdob design`` prints: the requirements in one line, one line per observer
    (parameters, predicted and measured error, headroom, binding constraint), the ratio to
    the tuned Chen observer and condition (15) for the chosen design.

    Parameters
    ----------
    result : DesignResult
        The result of :func:`imdob.design.search.design`.

    Returns
    -------
    str
        Lines for a terminal (no trailing newline).
    """
    d = result.requirements.digital
    lines = [
        f"Design for {result.scenario} at {d.sample_rate:g} Hz ({d.method}, delay {d.delay}), "
        f"{len(result.samples)} uncertainty samples, mismatch band "
        f"+-{100 * result.requirements.mismatch_band:g} %, {result.seconds:.0f} s"
        + (" (time budget hit)" if result.budget_hit else ""),
        f"  computed torque alone: measured {result.computed_torque_run.text}",
    ]
    for o in result.observers:
        cells = o.cells()
        if cells is None:
            lines.append(f"  {o.name}: no design ({o.reason})")
            continue
        parameters, predicted, measured, without, headroom, binding = cells
        lines.append(
            f"  {o.name}: {parameters}; predicted {predicted}, measured {measured} (without "
            f"tau_d: {without}); headroom {headroom}; binding: {binding}"
        )
    ratio = result.ratio("proposed") if any(o.name == "chen" for o in result.observers) else None
    if ratio is not None:
        lines.append(f"  proposed vs tuned Chen: {ratio:.3g}x lower steady-state error")
    lines.append(
        f"  condition (15) for the chosen proposed design: {result.certificate['status']} "
        f"({result.certificate['meaning']})"
    )
    return "\n".join(lines)


def design_markdown(result: DesignResult) -> str:
    """The design report ``design.md``: the summary (:func:`design_text`), the requirements,
    each observer tuned, and condition (15) for the chosen design.

    Parameters
    ----------
    result : DesignResult
        As for :func:`design_text`.

    Returns
    -------
    str
        The Markdown of ``design.md`` (it ends with a newline).
    """
    d = result.requirements.digital
    lines = [
        f"# Design: {result.scenario} at {d.sample_rate:g} Hz",
        "",
        "## Summary",
        "",
        *(f"    {line}" for line in design_text(result).split("\n")),
        "",
        "## Requirements",
        "",
        f"- rate {d.sample_rate:g} Hz, discretization `{d.method}`, delay {d.delay} sample(s), "
        f"velocity `{d.velocity}`, torque limits "
        f"{list(d.torque_limits) if d.torque_limits else 'none'}, encoder resolution "
        f"{d.encoder_resolution:g} rad, angle noise {d.angle_noise:g} rad",
        f"- hard constraints: 1 - rho >= {result.requirements.radius_margin:g} (1 - rho of "
        "computed torque) at every sample; the continuous coupled loop stable at every "
        "sample; the commanded torque within the limits in the sampled-data run",
        f"- uncertainty: {len(result.samples)} samples (sampled, not every configuration): "
        + "; ".join(result.samples[:6])
        + (" ..." if len(result.samples) > 6 else ""),
        f"- objective: the predicted steady-state error (disturbance with its frequencies "
        f"within +-{100 * result.requirements.mismatch_band:g} %, plus the model's residual "
        f"along the reference, fitted with {100 * result.residual_fit_error:.2g} % rms left "
        "out), confirmed by 10 s sampled-data runs that decide",
        "",
        "## Each observer, tuned",
        "",
        "| observer | parameters | predicted | measured | without tau_d | headroom | binding "
        "constraint |",
        "|---|---|---|---|---|---|---|",
    ]
    for o in result.observers:
        cells = o.cells() or ("-",) * 5 + (o.reason,)
        lines.append("| " + " | ".join((o.name, *cells)) + " |")
    ct = result.computed_torque_run
    lines += [
        f"| computed torque | kp, kd of the scenario | "
        f"{result.computed_torque.predicted_error:.3g} rad | {ct.text} | - | 1 | - |",
        "",
        "The prediction is the sampled linear loop's response at each sample; it leaves out "
        "the sampled tracking of the reference (an effect of order Ts, the column 'without "
        "tau_d' measures it), so the runs rank the finalists.",
        "",
        "## Condition (15) for the chosen design",
        "",
        f"**{result.certificate['status']}**: {result.certificate['meaning']}.",
        "",
        "![trade-off](design_tradeoff.png)",
        "",
    ]
    return "\n".join(lines)
