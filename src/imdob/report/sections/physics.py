"""Section 5's runs on the actual arm's physics: its engine, its friction and actuator lag.

When the scenario's actual arm has friction, an actuator lag or names MuJoCo as its engine,
section 5 ends with the sampled-data runs of computed torque, the proposed controller and
Chen's observer at the scenario's rate (``[digital]``, else 1 kHz) on that engine
(:func:`~imdob.digital.physics.friction_study`), and, with friction, the friction error each
leaves in the tracking error and the share of it each observer removes. Other scenarios' section
5 is unchanged.
"""

from __future__ import annotations

from typing import Any

from imdob.digital.analysis import scenario_settings
from imdob.digital.physics import FrictionStudy, friction_study
from imdob.report.document import Block, Image, Paragraph, Table
from imdob.report.sections.common import SectionBuilder, SectionOutput, fmt
from imdob.scenario.model import Scenario

#: The figure's file stem and caption.
FIGURE = "time_friction_error"
CAPTION = "Friction's part of the tracking error: max over joints |e - e0| (sampled-data runs)"


def has_physics(scenario: Scenario) -> bool:
    """Whether the actual arm has friction, a lag or another engine than imdob's."""
    return (
        scenario.friction is not None or scenario.actuator is not None or scenario.engine != "imdob"
    )


def with_engine_runs(build: SectionBuilder) -> SectionBuilder:
    """``build`` followed, for a scenario with physics (:func:`has_physics`), by the runs on
    the actual arm's engine (module docstring) under ``"engine_runs"`` of its data."""

    def section(scenario: Scenario, context: dict[str, Any]) -> SectionOutput:
        out = build(scenario, context)
        if not has_physics(scenario):
            return out
        study = friction_study(scenario, scenario_settings(scenario)[0])
        blocks, figures = engine_blocks(study)
        return SectionOutput(
            out.blocks + blocks,
            {**out.data, "engine_runs": study.to_dict()},
            {**out.figures, **figures},
        )

    section.__doc__ = build.__doc__
    return section


def _cells(values: Any, percent: bool = False) -> str:
    if values is None:
        return "-"
    return ", ".join(f"{100 * v:.1f} %" if percent else fmt(v, 3) for v in values)


def engine_blocks(study: FrictionStudy) -> tuple[tuple[Block, ...], dict[str, Any]]:
    """The paragraph, the table and the figure of a :class:`FrictionStudy`."""
    reference = study.shares[0]
    text = (
        f"The actual arm on its engine: {study.engine}; the controllers sampled at "
        f"{study.settings.sample_rate:g} Hz through the digital implementation of section 6 "
        "(the continuous runs above are imdob's own dynamics)."
    )
    head = ["controller", "run", "ss max error per joint [rad]"]
    if study.has_friction:
        text += (
            " Friction metric: the friction error is rms over the horizon of e - e0 per joint, "
            "e the tracking error with the actual arm's friction and e0 that of the same run "
            "without it (same engine, samples and lag); removed is 1 - friction error / that "
            f"of {reference.controller}, which has no observer (it removes none)."
        )
        head += ["friction error per joint [rad]", "removed per joint"]
    rows = []
    for s in study.shares:
        ss = s.run.metrics().ss_max_error if s.run.success else None
        row = [s.controller, s.run.summary if not s.run.success else "finished", _cells(ss)]
        if study.has_friction:
            row += [_cells(s.friction_error), _cells(s.removed(reference), percent=True)]
        rows.append(tuple(row))
    blocks: list[Block] = [
        Paragraph(text),
        Table(tuple(head), tuple(rows), caption="Runs on the actual arm's engine"),
    ]
    figures: dict[str, Any] = {}
    if study.has_friction:
        figures[FIGURE] = study.plot()
        blocks.append(Image(f"figures/{FIGURE}.png", CAPTION))
    return tuple(blocks), figures
