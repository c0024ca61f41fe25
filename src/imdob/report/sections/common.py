"""What every section builder shares: its output type and the number formats of the report."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from matplotlib.figure import Figure

from imdob.report.document import Block
from imdob.scenario.model import Scenario


@dataclass(frozen=True)
class SectionOutput:
    """What one report stage produced: document blocks, JSON data and figures by file stem."""

    blocks: tuple[Block, ...]
    data: dict[str, Any] = field(default_factory=dict)
    figures: dict[str, Figure] = field(default_factory=dict)


#: ``builder(scenario, context)``: ``context`` is where a stage leaves result objects that later
#: stages reuse (the loop analysis for the robustness and time-domain sections) and the summary
#: reads (:func:`imdob.report.summary.report_summary`).
SectionBuilder = Callable[[Scenario, dict[str, Any]], SectionOutput]


def fmt(x: float, digits: int = 4) -> str:
    """Numbers in the report: ``digits`` significant digits, the same text as in results.json."""
    return f"{x:.{digits}g}"


def opt(x: float | None, digits: int = 4) -> str:
    """:func:`fmt`, or ``-`` for a number that does not exist (``None``, infinite or NaN)."""
    return "-" if x is None or not math.isfinite(x) else fmt(x, digits)


def complex_text(p: complex) -> str:
    """``-1`` or ``-2+1j``."""
    return fmt(p.real) if p.imag == 0 else f"{fmt(p.real)}{p.imag:+.4g}j"


def yes_no(v: bool | None, undecided: str = "undecided (see assumptions)") -> str:
    """``yes``, ``**no**`` (bold: it needs attention) or ``undecided``."""
    return undecided if v is None else ("yes" if v else "**no**")
