"""Section 2 of the report: the internal model, ``Q_chi`` and ``1 - Q_chi`` exactly, the poles."""

from __future__ import annotations

from typing import Any

from imdob.exact.certificate import certify_poles
from imdob.exact.typeset import INVERSE, ONE_MINUS_Q, equation, pole_text
from imdob.report.document import Block, Image, Math, Paragraph, Table
from imdob.report.sections.common import SectionOutput, fmt, yes_no
from imdob.scenario.model import Scenario


def internal_model_section(scenario: Scenario, context: dict[str, Any]) -> SectionOutput:
    """2. Internal model: delta, alpha, nu, ``1 - Q_chi`` and ``1/(1 - Q_chi)`` typeset (LaTeX in
    the Markdown, MathML in the HTML), the pole certificate.

    Parameters
    ----------
    scenario : Scenario
        Frequencies, ``alpha`` and ``sigma``.
    context : dict
        Not read (the certificate needs no earlier result); receives the certificate under
        ``"poles"``, for the summary.

    Returns
    -------
    SectionOutput
        The certificate at the scenario's numbers, the general one (``alpha`` and ``sigma``
        symbolic) under ``general``, and the pole map.
    """
    observer = scenario.internal_model_observer()
    frequencies = observer.internal_model.disturbance.frequencies
    cert = certify_poles(frequencies, sigma=observer.sigma, alpha_poles=observer.poles)
    general = certify_poles(frequencies, symbolic=True)
    data = cert.to_dict()
    data["general"] = {
        "one_minus_Q": str(general.one_minus_q_factored),
        "verified": general.verified,
        "assumptions": list(general.assumptions),
        "seconds": general.seconds,
    }
    expected = {complex(root) for root, _ in cert.expected_poles}
    pole_rows = tuple(
        (pole_text(root), str(multiplicity), "yes" if complex(root) in expected else "**no**")
        for root, multiplicity in cert.poles
    )
    verdict = "**verified**" if cert.verified else "**NOT verified**"
    blocks: tuple[Block, ...] = (
        Table(
            ("nu", "delta (delta_1..delta_nu)", "alpha (alpha_1..alpha_nu)", "sigma"),
            (
                (
                    str(cert.nu),
                    ", ".join(str(d) for d in cert.delta),
                    ", ".join(str(a) for a in cert.alpha),
                    str(cert.sigma),
                ),
            ),
            caption="Disturbance model D(s) = s^nu + delta_nu s^(nu-1) + ... + delta_1 and "
            "filter parameters (exact)",
        ),
        Paragraph(
            "Derived exactly (SymPy) from realization (11), with alpha and sigma kept as symbols:"
        ),
        _math(ONE_MINUS_Q, general.one_minus_q_factored),
        Paragraph("With this scenario's numbers:"),
        _math(ONE_MINUS_Q, cert.one_minus_q_factored),
        _math(INVERSE, 1 / cert.one_minus_q_factored),
        Table(
            ("pole of 1/(1 - Q_chi)", "multiplicity", "expected"),
            pole_rows,
            caption=f"Pole certificate: {verdict} (expected: 0 if in the set, ±j w_k, each simple)",
        ),
        Image(
            "figures/internal_model_poles.png",
            "Poles of 1/(1 - Q_chi) found exactly against the expected ones, and its zeros "
            "(the roots of p_alpha(sigma s): the filter's bandwidth)",
        ),
        Table(
            ("exact check", "result"),
            tuple((name, yes_no(value)) for name, value in cert.checks.items()),
        ),
        Paragraph(
            "max |1 - Q_chi(j w_k)| over the disturbance frequencies, evaluated in floating "
            "point from the well-conditioned realization: "
            f"{fmt(cert.max_abs_one_minus_q_at_frequencies, 3)}"  # type: ignore[arg-type]
            " (round-off; the exact value is 0). General (symbolic alpha, sigma) certificate: "
            + ("verified" if general.verified else "not verified")
            + " under: "
            + "; ".join(general.assumptions)
            + "."
        ),
    )
    context["poles"] = cert
    return SectionOutput(blocks, data, {"internal_model_poles": cert.plot()})


def _math(lhs: Any, rhs: Any) -> Math:
    """``lhs = rhs`` as a display formula (LaTeX and MathML from the same expressions)."""
    formula = equation(lhs, rhs)
    return Math(formula.latex, formula.mathml)
