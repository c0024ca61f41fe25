"""Section 3 of the report: the linearised loop in the frequency domain."""

from __future__ import annotations

from typing import Any

from imdob._display import bound_text, joints_text, stability
from imdob.loop.analysis import PER_JOINT_SCOPE, loop_analysis
from imdob.loop.text import nyquist_text, scale_text, verdict_nyquist_text
from imdob.report.document import Block, Image, Paragraph, Table
from imdob.report.sections.common import SectionOutput, fmt, opt
from imdob.scenario.model import Scenario

#: Captions of the loop figures this section does not place at a fixed point of its text.
_MORE_CAPTIONS = {
    "loop_admissible_scale": "Coupled loop: largest real part of the closed-loop poles against "
    "the scale s of the inertia error (s = 1: the actual arm)",
    "loop_time_error": "Tracking error of the linear loop in the time domain, every observer",
}


def frequency_section(scenario: Scenario, context: dict[str, Any]) -> SectionOutput:
    """3. Frequency domain: Bode, Nyquist with margins, notch depths, inertia-ratio limit.

    Parameters
    ----------
    scenario : Scenario
        The study.
    context : dict
        Receives the :class:`~imdob.loop.analysis.LoopAnalysis` under ``"loop"``.

    Returns
    -------
    SectionOutput
    """
    analysis = loop_analysis(scenario)
    context["loop"] = analysis
    loop = analysis.loop
    observers = loop.observers
    proposed = loop.observer("proposed")  # the paper's observer, the subject of the report
    # more than two joints: the coupled rows name the loop once (above), not per row
    where = loop.label if loop.n > 2 else None
    margin_rows = tuple(
        (
            _short(m.label, where).replace("(diagonal, SISO)", "(diagonal, SISO: the joint alone)"),
            bound_text(m.gain_margin),
            bound_text(m.gain_margin_db),
            bound_text(m.phase_margin),
            bound_text(m.gain_crossover),
            stability(m.stable, markdown=True),
            nyquist_text(m.nyquist_agrees, m.closed_loop_rhp_poles, markdown=True),
        )
        for key in (f"{proposed.name} L", *(f"{o.name} L_full" for o in observers))
        for m in analysis.margins[key]
    )
    verdicts = []
    for obs in observers:
        observer, name = obs.name, obs.label
        poles, scale = analysis.poles[observer], analysis.scale[observer]
        check = verdict_nyquist_text(analysis, observer, markdown=True)
        verdicts.append(
            f"With {name}: the coupled linear loop is {stability(poles.stable, markdown=True)} "
            f"(largest pole real part {fmt(poles.max_real)} 1/s; {check}); admissible scale of "
            f"the inertia error: {scale_text(scale, markdown=True)}."
        )
    notch_rows = tuple(
        (
            n.observer,
            fmt(n.frequency),
            "exactly 0" if n.exact_zero else fmt(n.magnitude),
            fmt(n.computed_torque),
            "-inf (exact zero)" if n.exact_zero else opt(n.attenuation_db),
        )
        for n in analysis.notches
    )
    prediction_rows = tuple(
        (
            observer,
            c["source"],
            fmt(c["frequency"]),
            ", ".join(fmt(a) for a in c["amplitude"]),
        )
        for observer in analysis.predictions
        for c in analysis.predictions[observer].components
    )
    peaks = "; ".join(
        f"{name} {joints_text(p.peak_with_reference, '.4g')}"
        for name, p in analysis.predictions.items()
    )
    ratio_rows = tuple(
        (
            str(j.joint + 1),
            fmt(j.m),
            fmt(j.m_bar),
            fmt(j.ratio),
            fmt(j.limit.mu_over_m_bar),
            opt(j.limit.limit, 7),
            opt(j.limit.limit_eig, 7),
            opt(j.limit.relative_agreement, 2),
        )
        for j in analysis.inertia
    )
    blocks: tuple[Block, ...] = (
        Paragraph(
            f"Linear loop of the {loop.label}, sigma = {fmt(proposed.sigma)}. "
            + " ".join(note[0].upper() + note[1:].rstrip(".") + "." for note in analysis.notes)
        ),
        Paragraph(
            "**Verdict** (from the closed-loop poles of the coupled loop at q*, which decide; "
            "the Nyquist count is a cross-check). " + " ".join(verdicts)
        ),
        Table(
            (
                "loop",
                "gain margin",
                "GM [dB]",
                "phase margin [deg]",
                "crossover [rad/s]",
                "verdict (poles)",
                "cross-check",
            ),
            margin_rows,
            caption="Margins (python-control convention: a gain margin below 1 means the loop "
            "tolerates that factor of gain reduction, i.e. a larger actual inertia; inf: no "
            "crossing, -: not determined); the verdict is from the poles of the loop each row "
            "closes",
        ),
        Image(
            "figures/loop_bode_margins.png",
            "Bode plots of the loop functions in the table (the coupled loop's rows; magnitude "
            "in dB, phase in degrees, python-control's bode_plot conventions) with the gain "
            "margin (segment to 0 dB at the phase crossover) and the phase margin (segment "
            "from -180 deg at the gain crossover) marked",
        ),
        Image("figures/loop_nyquist.png", "Nyquist plot of the loop at the plant input"),
        Table(
            (
                "observer",
                "omega [rad/s]",
                "|e/tau_d(j omega)|",
                "computed torque alone",
                "dB vs CT",
            ),
            notch_rows,
            caption="Notch depths of the error map (largest singular value)",
        ),
        Image(
            "figures/loop_bode_q.png",
            "Q (magnitude and phase) and |1 - Q| for joint 1, every observer: the "
            "proposed filter's 1 - Q_chi vanishes at 0 and at each w_k",
        ),
        Image(
            "figures/loop_bode_error.png",
            "|e/tau_d| per joint for every observer and computed torque alone; the gaps are "
            "exact zeros",
        ),
        Image(
            "figures/loop_singular_values.png",
            "Largest and smallest singular values of e/tau_d, S and L of the coupled arm at q*",
        ),
        Table(
            (
                "observer",
                "source",
                "omega [rad/s]",
                "predicted steady-state amplitude per joint [rad]",
            ),
            prediction_rows,
            caption="Linear prediction of the steady-state error per disturbance sinusoid "
            f"(peak incl. reference: {peaks} rad)",
        ),
        Table(
            (
                "joint",
                "m",
                "m-bar",
                "m/m-bar",
                "mu/m-bar",
                "limit (Nyquist)",
                "limit (eig A_psi)",
                "rel. agreement",
            ),
            ratio_rows,
            caption="Admissible inertia ratio m/m-bar of the fast loop (sigma -> 0), two "
            f"independent computations; {PER_JOINT_SCOPE}",
        ),
        Image("figures/loop_inertia_ratio.png", "Inertia-ratio limit against mu/m-bar"),
    )
    figures = analysis.plot()
    placed = {b.path for b in blocks if isinstance(b, Image)}
    blocks += tuple(
        Image(f"figures/{name}.png", _MORE_CAPTIONS.get(name, name))
        for name in figures
        if f"figures/{name}.png" not in placed
    )
    return SectionOutput(blocks, analysis.to_dict(), figures)


def _short(label: str, where: str | None) -> str:
    """``label`` with the loop's own label ``where`` (when given) replaced by ``coupled arm``."""
    return label if where is None else label.replace(where, "coupled arm")
