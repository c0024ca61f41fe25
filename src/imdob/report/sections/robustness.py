"""Section 4 of the report: condition (15) over the uncertainty sets, and the admissible scale."""

from __future__ import annotations

from typing import Any

from imdob._display import stability
from imdob.report.document import Block, BulletList, Image, Paragraph, Table
from imdob.report.sections.common import SectionOutput, fmt, opt
from imdob.robust.analysis import RobustResult, robust_analysis
from imdob.scenario.model import Scenario

#: The uncertainty sets the report answers for, in table order.
SETS = ("configuration", "box")


def robustness_section(scenario: Scenario, context: dict[str, Any]) -> SectionOutput:
    """4. Robustness: Hurwitz scan and P_psi certificate per uncertainty set, admissible scale.

    Condition (15) is a statement about the fast subsystem (``sigma -> 0``); the section pairs
    it with the closed-loop poles of the linearised loop at the scenario's ``sigma``. For a
    URDF arm the one set is its configurations (Sobol points inside the joint limits, times
    the payload mass ranges), searched within :data:`ROBOT_TIME_LIMIT`, without the scale
    bisection (:func:`robot_analysis`).

    Parameters
    ----------
    scenario : Scenario
        The study.
    context : dict
        Reads the :class:`~imdob.loop.analysis.LoopAnalysis` of section 3 under ``"loop"``;
        receives the :class:`~imdob.robust.analysis.RobustResult` of each set under
        ``"robustness"``, for the summary.

    Returns
    -------
    SectionOutput
        ``robust_analysis(...).to_dict()`` per set, and a figure per set.
    """
    if scenario.robot is not None:
        results = {"configuration": robot_analysis(scenario)}
        blocks: list[Block] = [Paragraph(ROBOT_INTRO)]
    else:
        results = {name: robust_analysis(scenario, name) for name in SETS}
        blocks = [Paragraph(PAPER_INTRO)]
    rows = tuple(_row(name, r) for name, r in results.items())
    blocks += [
        Table(
            (
                "set",
                "samples searched / scanned",
                "Hurwitz",
                "max Re eig(A_psi)",
                "common P_psi",
                "margin on dense grid",
                "cond P",
                "admissible scale",
                "Hurwitz up to scale",
            ),
            rows,
            caption="Robustness of the fast subsystem (margin: largest eigenvalue of "
            "P A + A^T P + I on the dense grid; negative means (15) holds there)",
        ),
        BulletList(tuple(item for r in results.values() for item in _findings(r))),
    ]
    loop = context.get("loop")
    if loop is not None:
        worst = loop.closed_loop_max_real["proposed"]
        verdict = stability(worst < 0, markdown=True)
        where = "" if scenario.robot is None else f" at q* ({loop.loop.label})"
        blocks.append(
            Paragraph(
                "Condition (15) is a statement for sigma small enough: it concerns the fast "
                "subsystem (sigma -> 0) and does not say below which sigma it carries over to "
                "the loop. At this scenario's sigma = "
                f"{fmt(scenario.internal_model_observer().sigma)} the linearised "
                f"closed loop{where} with the proposed observer (section 3) has its largest "
                f"pole real part at {fmt(worst)} 1/s: {verdict}."
            )
        )
    for name in results:
        blocks.append(
            Image(
                f"figures/robust_{name}.png",
                f"{name} set: largest real eigenvalue of A_psi per sample and, where a P_psi "
                "was found, the margin of condition (15) on the dense grid",
            )
        )
    context["robustness"] = results
    data = {name: r.to_dict() for name, r in results.items()}
    figures = {f"robust_{name}": r.plot() for name, r in results.items()}
    return SectionOutput(tuple(blocks), data, figures)


PAPER_INTRO = (
    "Condition (15) asks for one P_psi = P_psi^T > 0 with P_psi A_psi + A_psi^T P_psi "
    "<= -I for every admissible (M, M-bar). A_psi (eq. 14) is scanned for stability, a "
    "common P_psi is searched on the sampled set (interior-point method, no external "
    "solver), and the certificate is re-checked on a denser grid than the one searched. "
    "The admissible scale s moves the actual inertia along the geodesic from M-bar "
    "(s = 0) to M (s = 1) and beyond (each inertia ratio r becomes r^s)."
)
ROBOT_INTRO = (
    "Condition (15) asks for one P_psi = P_psi^T > 0 with P_psi A_psi + A_psi^T P_psi <= -I "
    "for every admissible (M, M-bar); for this arm the admissible pairs are (M(q), M-bar(q)) "
    "of the actual and the nominal arm at the same configuration q (and every payload mass of "
    "a payload's mass_range). This is a sampled check: A_psi (eq. 14) is scanned on "
    "configurations of a seeded Sobol sequence inside the joint limits, and a local search "
    "looks for a worse configuration from the worst samples; a common P_psi is searched on a "
    "subset (interior-point method, no external solver), re-checked on all the scanned "
    "configurations and, where it fails, searched again with the violated ones added; a "
    "second local search looks for a configuration between the samples where P_psi fails. "
    "Neither covers every q: what the table says holds at the samples and the points found. "
    "The admissible scale is not bisected here (`imdob lmi` does, given the time)."
)
#: Seconds the report gives the P_psi search of a URDF arm (with its refinement); the Hurwitz
#: scan of :data:`ROBOT_DENSE` configurations and the local searches come on top (measured
#: for the Panda: about 5 s).
ROBOT_TIME_LIMIT = 15.0


def robot_analysis(scenario: Scenario) -> RobustResult:
    """Condition (15) over a URDF arm's configurations, within the report's time budget.

    Parameters
    ----------
    scenario : Scenario
        A scenario with ``[plant] robot``.

    Returns
    -------
    RobustResult
        Searched on the default number of configurations, verified (and scanned) on
        :data:`~imdob.robust.defaults.ROBOT_DENSE`, the search with its refinement cut at
        :data:`ROBOT_TIME_LIMIT` seconds, no scale bisection.
    """
    return robust_analysis(scenario, "configuration", scale=False, time_limit=ROBOT_TIME_LIMIT)


def _findings(r: RobustResult) -> tuple[str, ...]:
    """The bullet points of one set: what it holds, what the searches found, how it ended."""
    items = [f"{r.uncertainty.description}. {r.search.message}."]
    local = r.hurwitz.local
    if local is not None:
        sign = "Hurwitz" if r.hurwitz.hurwitz else "**not Hurwitz**"
        items.append(
            f"A_psi is {sign} on the {r.dense.n_samples} sampled configurations and at the "
            f"worst point the local search found ({local.evaluations} evaluations from the "
            f"{local.starts} worst samples): max Re eig(A_psi) = {fmt(local.value)}. A search, "
            "not a proof for all q."
        )
    if r.refinement is not None:
        items.append(f"Refinement: {r.refinement.summary}.")
    between = r.lmi_local
    if between is not None:
        found = (
            "no violation found" if between.value <= 0
            else "**P_psi violates (15) there: not certified**"
        )  # fmt: skip
        items.append(
            f"Between the samples, a local search for the largest lambda_max(P A + A^T P + I) "
            f"({between.evaluations} evaluations) reached {fmt(between.value)}: {found}."
        )
    if "q1" in r.uncertainty.where:  # a URDF arm's sampled configurations
        items.append(f"Verdict: {_verdict(r)}; {r.seconds:.1f} s.")
    return tuple(items)


def _verdict(r: RobustResult) -> str:
    """Holds at the samples, fails (with what shows it), or neither, for a sampled arm."""
    if r.verified:
        return (
            "**condition (15) holds at every sampled configuration** and no violation was found "
            "between them (a sampled check, not a proof for all q)"
        )
    if not r.hurwitz.hurwitz:
        local, sampled = r.hurwitz.local, float(r.hurwitz.max_real.max())
        where = f"sampled configuration {r.hurwitz.worst}"
        if local is not None and local.value > sampled:
            where = "the configuration the local search found"
        return (
            f"**condition (15) FAILS**: A_psi is not Hurwitz at {where} (max Re eig = "
            f"{fmt(r.hurwitz.value)}), so no P_psi exists"
        )
    if r.search.status == "infeasible":
        return (
            "**condition (15) FAILS**: no common P_psi exists even for the searched "
            "configurations (dual matrices prove it)"
        )
    return (
        "**not certified**: no P_psi was shown to hold at every sampled configuration, and "
        "none was shown not to exist"
    )


def _row(name: str, r: RobustResult) -> tuple[str, ...]:
    """One row of the robustness table."""
    v, scale = r.verification, r.scale
    return (
        name,
        f"{r.uncertainty.n_samples} / {r.dense.n_samples}",
        "yes" if r.hurwitz.hurwitz else "**no**",
        fmt(r.hurwitz.value),
        "**yes**" if r.feasible else f"no ({r.search.status})",
        opt(None if v is None else v.margin),
        opt(None if v is None else v.P_max_eig / v.P_min_eig, 3),
        opt(None if scale is None else scale.admissible),
        opt(None if scale is None else scale.hurwitz_limit),
    )
