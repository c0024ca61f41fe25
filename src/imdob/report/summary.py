"""The summary at the top of the report: one line per question, its verdict, and the section
that holds the evidence.

Every verdict is read from the typed results the sections computed and left in the build's
``context`` (the certificate, the loop and digital analyses, the condition (15) results, the
runs), never computed again, and said in the words the sections and the command line use
(:func:`imdob._display.stability`, :func:`imdob.loop.text.scale_text`), so the summary cannot
say something the sections do not. :func:`report_summary` returns both the document blocks and
the same verdicts as data (``results.json`` key ``summary``), each line with the section key and
the values it quotes.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from imdob._display import stability
from imdob.digital.analysis import DigitalAnalysis
from imdob.digital.controller import CT
from imdob.exact.certificate import SymbolicCertificate
from imdob.loop.analysis import LoopAnalysis
from imdob.loop.text import scale_text
from imdob.report.document import Block, Paragraph, Table
from imdob.report.sections import SECTIONS
from imdob.report.sections.common import fmt, opt
from imdob.report.sections.observers import steady_state_error
from imdob.robust.analysis import RobustResult
from imdob.scenario.model import Scenario
from imdob.simulation.simulate import SimulationResult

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
        The values the verdict quotes, read from the section's typed result (the same values
        the section stores in ``results.json``).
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
    scenario: Scenario, context: dict[str, Any]
) -> tuple[tuple[Block, ...], list[SummaryLine]]:
    """The summary's blocks and lines from the sections' typed results.

    Parameters
    ----------
    scenario : Scenario
        The study (the observers' names and labels).
    context : dict
        What the sections left for the later ones (see
        :data:`~imdob.report.sections.common.SectionBuilder`): ``poles`` (the
        :class:`~imdob.exact.certificate.SymbolicCertificate`),
        ``loop`` (:class:`~imdob.loop.analysis.LoopAnalysis`), ``robustness`` (a
        :class:`~imdob.robust.analysis.RobustResult` per set), ``digital``
        (:class:`~imdob.digital.analysis.DigitalAnalysis`) and ``runs`` (the observers'
        section's runs by controller); a missing one leaves its lines out.

    Returns
    -------
    blocks : tuple of Block
        A paragraph and the table (question, verdict, evidence as a link to the section).
    lines : list of SummaryLine
        The same lines as data.
    """
    lines = [
        *_poles(context.get("poles")),
        *_loop(scenario, context.get("loop")),
        *_condition_15(context.get("robustness")),
        *_digital(context.get("digital")),
        *_steady_state(scenario, context.get("runs")),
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


def _poles(cert: SymbolicCertificate | None) -> list[SummaryLine]:
    if cert is None:
        return []
    verdict = (
        f"**verified** (exactly): {len(cert.poles)} simple poles, each one expected"
        if cert.verified
        else "**NOT verified**: see the failed exact checks"
    )
    return [
        SummaryLine(
            "poles_certified",
            "Poles of 1/(1 - Q_chi) certified at 0 and ±j w_k",
            verdict,
            "internal_model",
            {"verified": cert.verified},
        )
    ]


def _loop(scenario: Scenario, analysis: LoopAnalysis | None) -> list[SummaryLine]:
    if analysis is None:
        return []
    lines = []
    for obs in scenario.observers:
        poles, scale = analysis.poles[obs.name], analysis.scale[obs.name]
        lines.append(
            SummaryLine(
                f"loop_stable.{obs.name}",
                f"Continuous coupled loop, {obs.label}",
                f"{stability(poles.stable, markdown=True)} (largest pole real part "
                f"{fmt(poles.max_real)} 1/s); {scale_text(scale, markdown=True, brief=True)}",
                "frequency_domain",
                {
                    "stable": poles.stable,
                    "max_real_pole": poles.max_real,
                    "admissible": scale.admissible,
                    "inadmissible": scale.inadmissible,
                    "actual_stable": scale.actual_stable,
                },
            )
        )
    return lines


def _condition_15(results: dict[str, RobustResult] | None) -> list[SummaryLine]:
    if results is None:
        return []
    lines = []
    for name, r in results.items():
        hurwitz, status = r.hurwitz.hurwitz, r.search.status
        if r.verified:
            outcome = "found"
            v = r.verification
            checked = v.lmi.size if v is not None else r.uncertainty.n_samples
            verdict = f"**found**: a common P_psi, checked on {checked} samples of the set"
        elif not hurwitz or status == "infeasible":
            outcome = "proved impossible"
            why = (
                f"A_psi is not Hurwitz (max Re eig {fmt(r.hurwitz.value)})"
                if not hurwitz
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
                {"outcome": outcome, "verified": r.verified, "hurwitz": hurwitz, "status": status},
            )
        )
    return lines


def _unverified(r: RobustResult) -> str:
    """Why a set's condition (15) is neither found nor proved impossible."""
    if not r.feasible:
        return r.search.message
    if r.verification is not None and r.verification.holds:
        return (
            f"a P_psi holds on the {r.dense.n_samples} verification samples, but the local "
            "search between them found a violation"
        )
    why = "" if r.refinement is None else f"; refinement: {r.refinement.summary}"
    return (
        f"a P_psi holds on the {r.uncertainty.n_samples} searched samples, not on the "
        f"{r.dense.n_samples} verification samples{why}"
    )


def _digital(a: DigitalAnalysis | None) -> list[SummaryLine]:
    if a is None:
        return []
    s, limit, smallest = a.settings, a.limits["proposed"].value, a.sigma_min.value
    rate = s.sample_rate
    needs = f"; it needs {fmt(1 / limit, 3)} Hz" if limit else ""
    state = "yes" if a.stable() else f"**no**{needs}"
    which = (
        f"the smallest stable sigma at {rate:g} Hz is {fmt(smallest)}"
        if smallest is not None
        else f"**no sigma is stable at {rate:g} Hz** ({a.sigma_min.reason})"
    )
    return [
        SummaryLine(
            "digital",
            f"Implementable at {rate:g} Hz ({s.method}, delay {s.delay}) with sigma = "
            f"{fmt(a.sigma)}",
            f"{state}; {which}",
            "digital",
            {
                "sample_rate": rate,
                "stable": a.stable(),
                "sample_period_limit": limit,
                "sigma_min": smallest,
            },
        )
    ]


def _steady_state(
    scenario: Scenario, runs: dict[str, SimulationResult] | None
) -> list[SummaryLine]:
    if runs is None:
        return []
    labels = [(o.name, o.label) for o in scenario.observers] + [(CT, "computed torque alone")]
    lines = []
    for name, label in labels:
        error, run = steady_state_error(runs[name]), runs[name].summary
        lines.append(
            SummaryLine(
                f"steady_state.{name}",
                f"Steady-state error, {label}",
                f"{opt(error)} rad" if error is not None else f"**{run}**",
                "observers",
                {"ss_max_error": error, "run": run},
            )
        )
    return lines
