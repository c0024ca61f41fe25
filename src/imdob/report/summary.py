"""The summary at the top of the report: one line per question, its verdict, and the section
that holds the evidence.

Every verdict is read from the data the sections put in ``results.json`` (the ``results``
dictionary :func:`imdob.report.build.build_report` assembles), never computed again, so the
summary cannot say something the sections do not. :func:`report_summary` returns both the document
blocks and the same verdicts as data (``results.json`` key ``summary``), each line with the
section key and the values it quotes.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from imdob.digital.controller import CT
from imdob.report.document import Block, Paragraph, Table
from imdob.report.sections import SECTIONS
from imdob.report.sections.common import fmt, opt
from imdob.scenario.model import Scenario

__all__ = ["SUMMARY_HEADING", "SummaryLine", "report_summary"]

#: The summary's heading, before section 1.
SUMMARY_HEADING = "Summary"

_HEADINGS = {key: title for key, title, _ in SECTIONS}


@dataclass(frozen=True)
class SummaryLine:
    """One question of the summary.

    Attributes
    ----------
    key : str
        Stable name of the question (``poles_certified``, ``loop_stable.proposed``, ...).
    question : str
        What is asked, as the table prints it.
    verdict : str
        The answer (inline text: ``**bold**`` where it needs attention).
    section : str
        The ``results.json`` key of the section that holds the evidence.
    values : dict
        The section's values the verdict quotes, as the section stored them.
    """

    key: str
    question: str
    verdict: str
    section: str
    values: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: every field."""
        return asdict(self)


def report_summary(
    scenario: Scenario, results: dict[str, Any]
) -> tuple[tuple[Block, ...], list[SummaryLine]]:
    """The summary's blocks and lines from the sections' data.

    Parameters
    ----------
    scenario : Scenario
        The study (the observers' names and labels).
    results : dict
        The sections' data by ``results.json`` key (``internal_model``, ``frequency_domain``,
        ``robustness``, ``digital``, ``observers``); a missing section leaves its lines out.

    Returns
    -------
    blocks : tuple of Block
        A paragraph and the table (question, verdict, evidence as a link to the section).
    lines : list of SummaryLine
        The same lines as data.
    """
    lines = [
        *_poles(results.get("internal_model")),
        *_loop(scenario, results.get("frequency_domain")),
        *_condition_15(results.get("robustness")),
        *_digital(results.get("digital")),
        *_steady_state(scenario, results.get("observers")),
    ]
    rows = tuple(
        (line.question, line.verdict, f"[{_HEADINGS[line.section]}](#{_HEADINGS[line.section]})")
        for line in lines
    )
    blocks: tuple[Block, ...] = (
        Paragraph(
            "Each verdict below is the one its section computes (the same values, also in "
            "`results.json` under `summary`); the last column links to the evidence. The "
            "steady-state error is max |qd - q| over the second half of the nonlinear run, the "
            "largest over the joints."
        ),
        Table(("question", "verdict", "evidence"), rows),
    )
    return blocks, lines


def _pick(data: dict[str, Any], *keys: str) -> dict[str, Any]:
    """The values of ``keys`` in a section's data, as it stored them."""
    return {key: data[key] for key in keys}


def _poles(data: dict[str, Any] | None) -> list[SummaryLine]:
    if data is None:
        return []
    verdict = (
        f"**verified** (exactly): {len(data['poles'])} simple poles, each one expected"
        if data["verified"]
        else "**NOT verified**: see the failed exact checks"
    )
    return [
        SummaryLine(
            "poles_certified",
            "Poles of 1/(1 - Q_chi) certified at 0 and ±j w_k",
            verdict,
            "internal_model",
            {"verified": data["verified"]},
        )
    ]


def _loop(scenario: Scenario, data: dict[str, Any] | None) -> list[SummaryLine]:
    if data is None:
        return []
    lines = []
    for obs in scenario.observers:
        verdict, scale = data["verdict"][obs.name], data["admissible_scale"][obs.name]
        if scale["admissible"] is None:
            reach = "no inertia scale is admissible, not even s = 0"
        elif scale["inadmissible"] is None:
            reach = f"stable for every tested inertia scale up to s = {fmt(scale['s_max'])}"
        else:
            inside = "inside" if scale["actual_stable"] else "**OUTSIDE**"
            reach = f"admissible inertia scale s < {fmt(scale['admissible'])} (s = 1 {inside})"
        state = "stable" if verdict["stable"] else "**UNSTABLE**"
        lines.append(
            SummaryLine(
                f"loop_stable.{obs.name}",
                f"Continuous coupled loop, {obs.label}",
                f"{state} (largest pole real part {fmt(verdict['max_real_pole'])} 1/s); {reach}",
                "frequency_domain",
                {
                    **_pick(verdict, "stable", "max_real_pole"),
                    **_pick(scale, "admissible", "inadmissible", "actual_stable"),
                },
            )
        )
    return lines


def _condition_15(data: dict[str, Any] | None) -> list[SummaryLine]:
    if data is None:
        return []
    lines = []
    for name, r in data.items():
        if r["verified"]:
            outcome = "found"
            checked = r["verification"]["n_samples"] if r["verification"] else r["n_samples"]
            verdict = f"**found**: a common P_psi, checked on {checked} samples of the set"
        elif not r["hurwitz"] or r["status"] == "infeasible":
            outcome = "proved impossible"
            why = (
                f"A_psi is not Hurwitz (max Re eig {fmt(r['max_real_eig'])})"
                if not r["hurwitz"]
                else "no common P_psi exists even on the searched samples (dual certificate)"
            )
            verdict = f"**proved impossible**: {why}"
        else:
            outcome = "inconclusive"
            verdict = f"**inconclusive**: {_unverified(r)}"
        lines.append(
            SummaryLine(
                f"condition_15.{name}",
                f"Condition (15), {name} set",
                verdict,
                "robustness",
                {"outcome": outcome, **_pick(r, "verified", "hurwitz", "status")},
            )
        )
    return lines


def _unverified(r: dict[str, Any]) -> str:
    """Why a set's condition (15) is neither found nor proved impossible."""
    if not r["feasible"]:
        return str(r["message"])
    if r["verification"] is not None and r["verification"]["holds"]:
        return (
            f"a P_psi holds on the {r['dense_samples']} verification samples, but the local "
            "search between them found a violation"
        )
    refinement = r["refinement"]
    why = "" if refinement is None else f"; refinement: {refinement['summary']}"
    return (
        f"a P_psi holds on the {r['n_samples']} searched samples, not on the "
        f"{r['dense_samples']} verification samples{why}"
    )


def _digital(data: dict[str, Any] | None) -> list[SummaryLine]:
    if data is None:
        return []
    a = data["analysis"]
    rate, sigma, limit = a["sample_rate"], a["sigma"], a["sample_period_limit"]
    needs = f"; it needs {fmt(1 / limit, 3)} Hz" if limit else ""
    state = "yes" if a["stable"] else f"**no**{needs}"
    smallest = a["sigma_min"]
    which = (
        f"the smallest stable sigma at {rate:g} Hz is {fmt(smallest)}"
        if smallest is not None
        else f"**no sigma is stable at {rate:g} Hz** ({a['sigma_range']['reason']})"
    )
    return [
        SummaryLine(
            "digital",
            f"Implementable at {rate:g} Hz ({a['method']}, delay {a['delay']}) with sigma = "
            f"{fmt(sigma)}",
            f"{state}; {which}",
            "digital",
            _pick(a, "sample_rate", "stable", "sample_period_limit", "sigma_min"),
        )
    ]


def _steady_state(scenario: Scenario, data: dict[str, Any] | None) -> list[SummaryLine]:
    if data is None:
        return []
    labels = [(o.name, o.label) for o in scenario.observers] + [(CT, "computed torque alone")]
    return [
        SummaryLine(
            f"steady_state.{name}",
            f"Steady-state error, {label}",
            f"{opt(data[name]['ss_max_error'])} rad"
            if data[name]["ss_max_error"] is not None
            else f"**{data[name]['run']}**",
            "observers",
            _pick(data[name], "ss_max_error", "run"),
        )
        for name, label in labels
    ]
