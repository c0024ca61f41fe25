"""Section 5 of the report: the nonlinear closed loop against the paper's Section V.

For a URDF arm the runs are a subset (:func:`~imdob.simulation.reproduction.default_study`:
the scenario's sigma and ten times it, no alpha study), tabulated per joint with the torque
used against the URDF's effort, and never compared with the paper's numbers.
"""

from __future__ import annotations

import math
from typing import Any

from imdob.errors import SimulationError
from imdob.report.document import Block, BulletList, Image, Paragraph, Table
from imdob.report.sections.common import SectionOutput, fmt, opt
from imdob.scenario.model import Scenario
from imdob.simulation.reproduction import (
    PAPER_RMS_DIFF,
    PAPER_STEADY_STATE,
    PaperReproduction,
    reproduce_paper,
)
from imdob.simulation.simulate import SimulationResult

#: Figure captions by file stem (Figs. 2-7 of the paper).
_CAPTIONS = {
    "fig2_nominal": "Fig. 2: computed torque on the nominal plant without disturbance (q-bar)",
    "fig3_disturbance": "Fig. 3: the disturbance torques",
    "fig4_computed_torque": "Fig. 4: computed torque alone on the actual, disturbed plant",
    "fig5_proposed": "Fig. 5: the proposed controller (sigma = {sigma})",
    "fig6_sigma": "Fig. 6: q1 - q-bar1 for each sigma",
    "fig7_chen": "Fig. 7: tracking error, proposed against Chen's observer",
}

#: One row of the comparison: (quantity, ours, the paper's, the run behind ours).
Row = tuple[str, float | None, float | None, SimulationResult | None]


def _without_nominal(exc: SimulationError, options: dict[str, Any]) -> SectionOutput:
    """Section 5 when the nominal run q-bar did not finish (stopped by the ``--max-seconds``
    budget, diverged or failed): every other run is compared with it, so none is shown."""
    budget = options.get("max_seconds")
    hint = (
        f" (the wall-time budget per run is {fmt(budget)} s: raise it with --max-seconds)"
        if budget is not None
        else ""
    )
    text = (
        f"The nominal closed loop q-bar did not finish: {exc.reason}{hint}. Every run of this "
        "section is compared with q-bar, so no other run is shown."
    )
    data = {"nominal": {"success": False, "t_failure": exc.t, "reason": exc.reason}}
    return SectionOutput((Paragraph(text),), data, {})


def time_section(scenario: Scenario, context: dict[str, Any]) -> SectionOutput:
    """5. Time domain: Figs. 2-7, the sigma table beside the paper's, Chen, alpha sensitivity.

    A run that did not finish shows its status and time in place of its numbers.

    Parameters
    ----------
    scenario : Scenario
        The study.
    context : dict
        Reads the :class:`~imdob.loop.analysis.LoopAnalysis` of section 3 under ``"loop"``
        and the options of every simulation (``max_seconds``) under ``"simulate_options"``;
        receives the :class:`~imdob.simulation.reproduction.PaperReproduction` under
        ``"reproduction"``.

    Returns
    -------
    SectionOutput
        ``reproduce_paper(...).to_dict()`` plus the comparison table, and Figs. 2-7.
    """
    options = context.get("simulate_options", {})
    try:
        rep = reproduce_paper(scenario, **options)
    except SimulationError as exc:  # q-bar did not finish: a result, reported as such
        return _without_nominal(exc, options)
    context["reproduction"] = rep  # its runs at the scenario's settings, for section 7
    if not rep.paper_arm:
        return robot_time_section(rep)
    raw = _comparison(rep)
    rows = tuple((case, _run_cell(ours, run), opt(paper)) for case, ours, paper, run in raw)
    alpha_rows = tuple(
        (fmt(root), _run_cell(rep.rms_diff(run), run), opt(rep.steady_state(run)))
        for root, run in rep.alpha.items()
    )
    windows = rep.windows()
    blocks: list[Block] = [
        Paragraph(
            "Closed loop on the full nonlinear 2-DOF arm (actual parameters, disturbance "
            "applied), against the nominal closed loop q-bar (computed torque on the nominal "
            f"arm, no disturbance). Windows: rms over the {windows['rms']}; steady-state "
            f"error: {windows['steady_state']}."
        ),
        Table(("quantity [rad]", "imdob", "paper"), rows, caption="Against the paper's numbers"),
        _finding(rep),
        Table(
            (
                "roots of p_alpha (all at)",
                f"rms(q1 - q-bar1), sigma = {fmt(rep.alpha_sigma)}",
                "steady-state error",
            ),
            alpha_rows,
            caption="Why the digits differ from the paper's: alpha is not given there, and the "
            f"sigma = {fmt(rep.alpha_sigma)} number moves with it",
        ),
    ]
    if rep.failures:
        blocks[1:1] = [
            Paragraph(
                "Runs that did not finish (their numbers are missing below; sections 3 and 4 "
                "give the linear and robust-stability reasons a design can fail):"
            ),
            BulletList(tuple(f"**{name}**: {r.message}" for name, r in rep.failures.items())),
        ]
    loop = context.get("loop")
    chen = rep.steady_state(rep.chen)
    if loop is not None and chen is not None:
        predicted = loop.predictions["chen"].peak_with_reference
        blocks.append(
            Paragraph(
                "Linear prediction (section 3) of Chen's steady-state error peak per joint: "
                + ", ".join(fmt(v) for v in predicted)
                + f" rad, against {fmt(chen)} rad measured here (max over joints)."
            )
        )
    captions = {k: v.format(sigma=fmt(rep.main_sigma)) for k, v in _CAPTIONS.items()}
    figures = rep.plot()
    blocks += [Image(f"figures/{name}.png", captions.get(name, name)) for name in figures]
    blocks += [
        Paragraph(f"{captions[name].split(':')[0]} is not drawn: {why}.")
        for name, why in rep.omitted_figures().items()
    ]
    data = rep.to_dict()
    data["table"] = [{"case": c, "imdob": ours, "paper": paper} for c, ours, paper, _ in raw]
    return SectionOutput(tuple(blocks), data, figures)


#: Captions of the per-joint figures of a URDF arm.
_ROBOT_CAPTIONS = {
    "time_error": "Tracking error |qd - q| per joint, every disturbed run (log scale)",
    "time_diff_nominal": "|q - q-bar| per joint: the observers against the nominal loop",
    "time_torque": "Torque per joint of the proposed controller and of Chen's, against the "
    "URDF's effort limit",
}


def robot_time_section(rep: PaperReproduction) -> SectionOutput:
    """Section 5 for a URDF arm: the runs, per joint, and the torque used against the effort.

    Parameters
    ----------
    rep : PaperReproduction
        :func:`~imdob.simulation.reproduction.reproduce_paper` of the URDF scenario (its default
        subset of runs).

    Returns
    -------
    SectionOutput
        ``rep.to_dict()``, three per-joint tables and the figures of
        :func:`~imdob.simulation.figures.joint_figures`.
    """
    effort = rep.scenario.arm("actual").effort
    assert effort is not None  # a URDF arm states its limits
    n = len(effort)
    runs = {"ct": rep.ct}
    runs |= {f"proposed, sigma = {fmt(s)}": r for s, r in rep.proposed.items()}
    runs["Chen"] = rep.chen
    head = ("joint", *runs)

    def per_joint(values: Any) -> tuple[tuple[str, ...], ...]:
        return tuple(
            (
                str(i + 1),
                *(_run_cell(None, r) if not r.success else values(r, i) for r in runs.values()),
            )
            for i in range(n)
        )

    windows = rep.windows()
    sigmas = ", ".join(fmt(s) for s in rep.proposed)
    blocks: list[Block] = [
        Paragraph(
            f"Closed loop on the full nonlinear {n}-joint arm (Pinocchio dynamics, the actual arm "
            "of section 1, disturbance applied), against the nominal closed loop q-bar "
            "(computed torque on the model, no disturbance). Runs: computed torque alone, the "
            f"proposed controller at sigma = {sigmas} (the scenario's sigma and ten times it), "
            "and Chen's observer; the paper's sweep sigma = 0.1, 0.01, 0.001 and its alpha "
            "study are not run for a URDF arm, to keep the report within a minute "
            "(`imdob simulate --controller proposed --sigma S` runs any other). The paper's "
            "numbers are for its 2-link arm and are not compared here. Windows: rms over the "
            f"{windows['rms']}; steady-state error: {windows['steady_state']}."
        ),
    ]
    if rep.failures:
        blocks += [
            Paragraph("Runs that did not finish (their cells say how and when):"),
            BulletList(tuple(f"**{name}**: {r.message}" for name, r in rep.failures.items())),
        ]
    blocks += [
        Table(
            head,
            per_joint(lambda r, i: fmt(r.metrics(rep.nominal).rms_diff_nominal[i])),
            caption="rms(q - q-bar) per joint [rad], whole horizon",
        ),
        Table(
            head,
            per_joint(lambda r, i: fmt(r.metrics().ss_max_error[i])),
            caption="Steady-state error max |qd - q| per joint over the second half [rad]",
        ),
        Table(
            ("joint", "effort [N m]", *runs),
            tuple(
                (row[0], opt(float(e)) if e > 0 else "-", *row[1:])
                for e, row in zip(effort, per_joint(_torque_cell), strict=True)
            ),
            caption="Peak |tau| per joint [N m] and the share of the URDF's effort limit it uses "
            "(reported, not enforced)",
        ),
    ]
    figures = rep.plot()
    blocks += [Image(f"figures/{name}.png", _ROBOT_CAPTIONS[name]) for name in figures]
    return SectionOutput(tuple(blocks), rep.to_dict(), figures)


def _torque_cell(run: SimulationResult, joint: int) -> str:
    """``12.3 (14 %)``: the peak torque of a finished run and its share of the effort limit."""
    use = run.torque_use()
    assert use is not None and use.peak is not None and use.used is not None
    used = use.used[joint]
    return fmt(use.peak[joint], 3) + ("" if used is None else f" ({100 * used:.0f} %)")


def _comparison(rep: PaperReproduction) -> list[Row]:
    """The rows of the comparison with the paper, in report order."""
    chen = rep.steady_state(rep.chen)
    raw: list[Row] = [
        (f"rms(q1 - q-bar1), sigma = {fmt(s)}", rep.rms_diff(r), PAPER_RMS_DIFF.get(s), r)
        for s, r in rep.proposed.items()
    ]
    raw.append(("log-log slope of rms against sigma", rep.slope(), rep.paper_slope(), None))
    raw += [
        (f"steady-state error, proposed, sigma = {fmt(s)}", rep.steady_state(r), None, r)
        for s, r in rep.proposed.items()
    ]
    raw += [
        (
            "steady-state error, proposed (paper: sigma not stated)",
            None,
            PAPER_STEADY_STATE["proposed"],
            None,
        ),
        (
            f"steady-state error, Chen (c = {fmt(rep.scenario.observer('chen').to_table()['c'])})",
            chen,
            PAPER_STEADY_STATE["chen"],
            rep.chen,
        ),
    ]
    raw += [
        (f"Chen / proposed, sigma = {fmt(s)}", rep.ratio(r), rep.paper_ratio(), None)
        for s, r in rep.proposed.items()
    ]
    return raw


def _finding(rep: PaperReproduction) -> Paragraph:
    """Which sigma the paper's steady-state comparison matches, over the runs that finished."""
    finished = {
        s: (ratio, value)
        for s, r in rep.proposed.items()
        if (ratio := rep.ratio(r)) is not None and (value := rep.steady_state(r)) is not None
    }
    if not finished:
        return Paragraph(
            "No Chen / proposed steady-state ratio exists here: a run it needs did not finish."
        )
    paper = rep.paper_ratio()
    sigma = min(finished, key=lambda s: abs(math.log(finished[s][0] / paper)))
    ratio, value = finished[sigma]
    return Paragraph(
        "The paper does not say which sigma its steady-state comparison used. Here the ratio "
        f"Chen / proposed is closest to the paper's {fmt(paper)}x at sigma = {fmt(sigma)} "
        f"({fmt(ratio)}x, proposed {fmt(value)} rad against the paper's "
        f"{fmt(PAPER_STEADY_STATE['proposed'])} rad)."
    )


def _run_cell(x: float | None, run: SimulationResult | None) -> str:
    """A number of a simulation run, or how and when the run ended if it did not finish."""
    return run.summary if run is not None and not run.success else opt(x)
