"""The sections of the design report, one builder per capability.

A builder takes the scenario and a shared ``context`` (where earlier stages leave result
objects that later ones reuse, e.g. the simulations for the frequency-domain comparison) and
returns a :class:`SectionOutput`: document blocks, JSON data and named figures.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from matplotlib.figure import Figure

from imdob.document import Block, BulletList, Paragraph, Table
from imdob.scenario import Scenario, Signal


@dataclass(frozen=True)
class SectionOutput:
    """What one report stage produced."""

    blocks: tuple[Block, ...]
    data: dict[str, Any] = field(default_factory=dict)
    figures: dict[str, Figure] = field(default_factory=dict)


def fmt(x: float, digits: int = 4) -> str:
    """Numbers in the report: ``digits`` significant digits, the same text as in results.json."""
    return f"{x:.{digits}g}"


def _signal_text(signal: Signal, unit: str) -> str:
    terms = [fmt(signal.offset)] if signal.offset else []
    terms += [
        f"{fmt(s.amplitude)} sin({fmt(s.frequency)} t + {fmt(s.phase)})" for s in signal.sinusoids
    ]
    return (" + ".join(terms) or "0") + f" [{unit}]"


def scenario_section(scenario: Scenario, context: dict[str, Any]) -> SectionOutput:
    """1. Scenario: parameter tables, gains, reference, disturbance, solver settings."""
    names = ("m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2")
    units = ("kg", "kg", "m", "m", "m", "m", "kg m^2", "kg m^2")
    nominal, actual = scenario.nominal.to_dict(), scenario.actual.to_dict()
    plant = Table(
        ("parameter", "unit", "nominal (model)", "actual (plant)"),
        tuple((k, u, fmt(nominal[k]), fmt(actual[k])) for k, u in zip(names, units, strict=True)),
        caption=f"Link parameters (gravity {fmt(scenario.gravity)} m/s^2, "
        f"inertia model `{scenario.inertia_model}`)",
    )
    gains = Table(
        ("kp", "kd", "mu", "sigma", "Chen c", "alpha poles", "frequencies [rad/s]"),
        (
            (
                fmt(scenario.kp),
                fmt(scenario.kd),
                fmt(scenario.mu),
                fmt(scenario.sigma),
                fmt(scenario.chen_c),
                ", ".join(_complex_text(p) for p in scenario.alpha_poles),
                ", ".join(fmt(w) for w in scenario.frequencies),
            ),
        ),
        caption="Controller",
    )
    signals = Table(
        ("joint", "reference q_d", "disturbance tau_d"),
        tuple(
            (str(i + 1), _signal_text(r, "rad"), _signal_text(d, "N m"))
            for i, (r, d) in enumerate(zip(scenario.reference, scenario.disturbance, strict=True))
        ),
        caption="Reference and disturbance (phases in rad)",
    )
    solver = Table(
        ("q(0) [rad]", "q'(0) [rad/s]", "horizon [s]", "samples", "rtol", "atol"),
        (
            (
                ", ".join(fmt(v) for v in scenario.q0),
                ", ".join(fmt(v) for v in scenario.dq0),
                fmt(scenario.t_final),
                str(scenario.samples),
                fmt(scenario.rtol),
                fmt(scenario.atol),
            ),
        ),
        caption="Initial state and simulation settings",
    )
    return SectionOutput((plant, gains, signals, solver))


def _complex_text(p: complex) -> str:
    return fmt(p.real) if p.imag == 0 else f"{fmt(p.real)}{p.imag:+.4g}j"


def choices_section(scenario: Scenario, context: dict[str, Any]) -> SectionOutput:
    """6. Choices and ambiguities: each point of NOTES' list and the choice made here."""
    default_alpha = all(p == -1 for p in scenario.alpha_poles)
    items = (
        "**alpha** is not given in the paper. This report uses roots of p_alpha at "
        + ", ".join(_complex_text(p) for p in scenario.alpha_poles)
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
        "**Windows**: rms errors are over the whole horizon on the uniform grid; the "
        "steady-state error is max |q_d - q| over the second half of the horizon.",
    )
    return SectionOutput(
        (Paragraph("Where the paper is silent, this report chose:"), BulletList(items))
    )


def _centred(scenario: Scenario) -> bool:
    return all(
        abs(p.lc1 - p.l1 / 2) < 1e-12 and abs(p.lc2 - p.l2 / 2) < 1e-12
        for p in (scenario.nominal, scenario.actual)
    )


SectionBuilder = Callable[[Scenario, dict[str, Any]], SectionOutput]

#: ``(results.json key, heading, builder)`` in report order.
SECTIONS: tuple[tuple[str, str, SectionBuilder], ...] = (
    ("scenario", "1. Scenario", scenario_section),
    ("choices", "6. Choices and ambiguities", choices_section),
)
