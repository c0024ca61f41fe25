"""Section 6 of the report: where the paper is silent, and what this report chose."""

from __future__ import annotations

from typing import Any

from imdob.report.document import BulletList, Paragraph
from imdob.report.sections.common import SectionOutput, complex_text, fmt
from imdob.scenario.model import Scenario


def choices_section(scenario: Scenario, context: dict[str, Any]) -> SectionOutput:
    """8. Choices and ambiguities: each point the paper leaves open and the choice made here.

    Parameters
    ----------
    scenario : Scenario
        Its ``alpha_poles``, ``inertia_model``, centres of mass and grid name the choices.
    context : dict
        Not read.

    Returns
    -------
    SectionOutput
        One list; no data. For a URDF arm the paper-specific items (``d1``, ``lc``, the sets
        of section 4, the alpha study) give way to the choices made for it
        (:func:`robot_choices`).
    """
    if scenario.robot is not None:
        return robot_choices(scenario)
    poles = scenario.internal_model_observer().poles
    default_alpha = all(p == -1 for p in poles)
    items = (
        "**alpha** is not given in the paper. This report uses roots of p_alpha at "
        + ", ".join(complex_text(p) for p in poles)
        + (" (the default: binomial coefficients)" if default_alpha else "")
        + ". It changes every time-domain number: the alpha-sensitivity table in section 5 "
        "shows by how much.",
        f"**d1** of the inertia matrix: reading `{scenario.inertia_model}` "
        "(`consistent`: m1 lc1^2 + m2 l1^2 + Ic1; `literal`: m1 lc1^2 + m2 (l1^2 + lc2^2 + "
        "2 l1 lc2) + Ic1, which double-counts link 2). Set `plant.inertia_model` to change it.",
        "**lc** (centres of mass) is not given: "
        + (
            "lc = l / 2 for every link (Table I's inertias equal m l^2 / 3)."
            if _centred(scenario)
            else "this scenario sets lc explicitly."
        ),
        "**Which (M, M-bar) pairs condition (15) must hold for**: section 4 answers for two "
        "sets: `configuration` (the actual and nominal arm at the same q) and `box` (the "
        "paper's literal m- I <= M <= m+ I with M-bar over configurations).",
        "**Windows**: rms errors are over the whole horizon on the uniform grid "
        f"({scenario.samples} samples); the steady-state error is max |q_d - q| over the "
        "second half of the horizon.",
    )
    return SectionOutput(
        (Paragraph("Where the paper is silent, this report chose:"), BulletList(items))
    )


def robot_choices(scenario: Scenario) -> SectionOutput:
    """Section 6 for a URDF arm: the choices this report made beyond the paper.

    Parameters
    ----------
    scenario : Scenario
        Its observers' ``alpha_poles`` and ``c`` and its grid name the choices.

    Returns
    -------
    SectionOutput
        One list; no data.
    """
    n = scenario.n
    items = (
        "**alpha**: roots of p_alpha at "
        + ", ".join(complex_text(p) for p in scenario.internal_model_observer().poles)
        + " (`observer.internal_model.alpha_poles`); it changes every time-domain number (no "
        "alpha study is run for a URDF arm: `imdob simulate --alpha-poles` runs one).",
        f"**Chen's gain** X = c L_{n} with L_{n} the lower-triangular {n}x{n} matrix of ones "
        f"(c = {fmt(scenario.observer('chen').to_table()['c'])}): the paper's c [[1, 0], "
        f"[1, 1]] extended to {n} joints, a choice of imdob.",
        "**q*** of the linearised loop (sections 3 and 4): the reference at t = 0, inside the "
        "joint limits (`imdob loop --configuration` takes another).",
        "**Runs of section 5**: the scenario's sigma and ten times it, without the paper's "
        "sigma sweep and alpha study, so the report stays within a minute.",
        "**Torque limits**: the URDF's effort per joint is reported against the peak torque "
        "used, not enforced (enforcing it belongs to the digital implementation).",
        "**Windows**: rms errors are over the whole horizon on the uniform grid "
        f"({scenario.samples} samples); the steady-state error is max |q_d - q| over the "
        "second half of the horizon.",
    )
    return SectionOutput((Paragraph("For this URDF arm, this report chose:"), BulletList(items)))


def _centred(scenario: Scenario) -> bool:
    return all(
        abs(p.lc1 - p.l1 / 2) < 1e-12 and abs(p.lc2 - p.l2 / 2) < 1e-12
        for p in (scenario.nominal, scenario.actual)
    )
