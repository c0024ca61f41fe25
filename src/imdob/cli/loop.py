"""``imdob loop``: margins, notches and the admissible inertia ratio of the linearised loop.

Without ``--m-bar`` the arm is linearised at ``q*`` (``--configuration``, default the
reference offsets for the paper's arm, the reference at t = 0 for a URDF arm) and analysed per
joint (diagonal SISO loops) and coupled (loop-at-a-time, one row per joint).
With ``--m-bar X`` one joint is analysed alone (SISO) with model inertia ``X``; its actual
inertia is ``--m`` or, by default, ``X`` times that joint's actual/nominal ratio
``M_jj(q*) / M-bar_jj(q*)`` (``--joint``, default 1), so the relative inertia error of the
scenario is kept. ``--out DIR`` writes ``loop.json`` and the figures as PNG.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from imdob.cli.common import (
    CommandOutput,
    apply_design_options,
    load_scenario_from_args,
    output_folder,
    parse_list,
    to_jsonable,
    write_outputs,
)
from imdob.errors import InputError, require_positive
from imdob.observer import OBSERVERS
from imdob.observer.internal_model import gains_text
from imdob.scenario.expressions import parse_expression, parse_integer


def register(
    subparsers: argparse._SubParsersAction, parents: list[argparse.ArgumentParser]
) -> None:
    """Add the ``loop`` subcommand."""
    parser = subparsers.add_parser(
        "loop",
        parents=parents,
        help="linearised loop: margins, notch depths, admissible inertia ratio",
        description=__doc__.split("\n\n", 1)[1].replace("``", ""),
    )
    parser.add_argument(
        "--configuration",
        metavar="Q1,...",
        help="q* [rad], one angle per joint (default: the reference offsets; for a URDF arm "
        "the reference at t = 0)",
    )
    parser.add_argument(
        "--m-bar", metavar="X", help="analyse one joint (SISO) with model inertia X [kg m^2]"
    )
    parser.add_argument(
        "--m",
        metavar="Y",
        help="actual inertia with --m-bar (default: X times the joint's actual/nominal ratio)",
    )
    parser.add_argument(
        "--joint",
        metavar="J",
        help="joint for --m-bar (its disturbance and default ratio; default 1)",
    )
    parser.add_argument("--sigma", metavar="S", help="override controller.sigma, 0 < S < 1")
    parser.add_argument("--frequencies", metavar="LIST", help="override the frequency set")
    parser.add_argument(
        "--alpha-poles", metavar="LIST", help="roots of p_alpha (write --alpha-poles=-1,-2,...)"
    )
    parser.add_argument(
        "--omega",
        metavar="LIST",
        help="frequency grid [rad/s] for the responses (positive, strictly increasing)",
    )
    parser.add_argument(
        "--time-domain",
        action="store_true",
        help="also simulate the linearised loop over the horizon (rms, steady-state error)",
    )
    parser.add_argument("--out", metavar="DIR", help="write loop.json and figures/*.png here")


def run(args: argparse.Namespace) -> CommandOutput:
    """Analyse the loop; JSON keys as the README lists them, plus details."""
    from imdob.loop.analysis import loop_analysis
    from imdob.loop.linear import validate_configuration, validate_omega

    scenario = apply_design_options(load_scenario_from_args(args), args)
    out = output_folder("--out", args.out, ["loop.json"])
    configuration = None
    if args.configuration is not None:
        configuration = validate_configuration(
            parse_list("--configuration", args.configuration), scenario.n, "--configuration"
        )
    m_bar = None
    if args.m_bar is not None:
        m_bar = _inertia("--m-bar", args.m_bar)
    m = None if args.m is None else _inertia("--m", args.m)
    if (
        m is not None
        and m_bar is not None
        and not (1 / MAX_INERTIA_RATIO <= m / m_bar <= MAX_INERTIA_RATIO)
    ):
        raise InputError.rule(
            "--m",
            f"be within a factor {MAX_INERTIA_RATIO:g} of --m-bar = {m_bar:g} (m / m-bar in "
            f"[{1 / MAX_INERTIA_RATIO:g}, {MAX_INERTIA_RATIO:g}])",
            m,
        )
    for option, text in (("--m", args.m), ("--joint", args.joint)):
        if text is not None and m_bar is None:
            raise InputError.rule(option, "be given only together with --m-bar", text)
    joint = 1
    if args.joint is not None:
        joint = parse_integer("--joint", args.joint, low=1, high=scenario.n)
    omega = None
    if args.omega is not None:
        omega = validate_omega(
            parse_list("--omega", args.omega),
            "--omega",
            scenario.observer("proposed").internal_model.nu,
        )
    result = loop_analysis(
        scenario,
        configuration,
        m_bar=m_bar,
        m=m,
        joint=joint,
        omega=omega,
        time_domain=args.time_domain,
    )
    data = to_jsonable(result.to_dict())  # a non-finite number fails before any file
    files: list[str] = []
    if out is not None:
        files = _write(out, result, data)
    return CommandOutput(data=data, text=_text(data, files), files=tuple(files))


#: ``--m-bar`` and ``--m`` [kg m^2] lie in this range; beyond it the loop's numbers overflow.
INERTIA_RANGE = (1e-9, 1e9)
#: ... and ``m / m-bar`` within this factor of 1.
MAX_INERTIA_RATIO = 1e6


def _inertia(name: str, text: str) -> float:
    """A SISO inertia option, positive and in :data:`INERTIA_RANGE`."""
    value = require_positive(name, parse_expression(name, text))
    low, high = INERTIA_RANGE
    if not low <= value <= high:
        raise InputError.rule(name, f"be in [{low:g}, {high:g}] kg m^2", value)
    return value


def _write(out: Path, result: object, data: dict) -> list[str]:
    """Write ``loop.json`` and the figures (:func:`~imdob.cli.common.write_outputs`: checked
    again, manifest first, nothing left half-written); everything is computed before."""
    text = json.dumps(data, indent=1, allow_nan=False)
    figures = result.plot()  # type: ignore[attr-defined]
    outputs: dict[str, tuple[Callable[[IO[Any]], None], bool]] = {
        "loop.json": (lambda stream: stream.write(text), False)
    }
    for stem, fig in figures.items():
        outputs[f"figures/{stem}.png"] = (
            lambda stream, fig=fig: fig.savefig(stream, format="png", dpi=120),
            True,
        )
    return write_outputs("--out", out, outputs)


def _text(d: dict, files: list[str]) -> str:
    names = list(d["verdict"])
    labels = {name: OBSERVERS[name].label + ":" for name in names}
    width = max(len(label) for label in labels.values()) + 1
    coupled = d["mode"] == "coupled"
    which = "the coupled linear loop at q*" if coupled else "the linear loop"
    lines = [
        f"{d['label']} (scenario {d['scenario']}, sigma = {d['sigma']:g}, "
        f"mu = {gains_text(d['mu'])})",
        f"verdict, from the closed-loop poles of {which}:",
    ]
    for obs, v in d["verdict"].items():
        lines.append(
            f"  {labels[obs]:<{width}}{'stable' if v['stable'] else 'UNSTABLE'}, max Re pole "
            f"{v['max_real_pole']:.4g} 1/s ({_nyquist(v)})"
        )
    lines.append(
        "admissible scale s of the inertia error along M_s = M-bar^(1/2) (M-bar^(-1/2) M "
        "M-bar^(-1/2))^s M-bar^(1/2) (s = 0 nominal, s = 1 the actual arm):"
    )
    for obs, r in d["admissible_scale"].items():
        lines.append(f"  {labels[obs]:<{width}}{_scale(r)}")
    scope = " (coupled loop-at-a-time, tau_r frozen)" if coupled else " (tau_r frozen)"
    unresolved = [m["notes"][0] for m in d["margins"]["proposed L"] if _undetermined(m)]
    margin_line = (
        f"gain margin {_f(d['gain_margin'], '.4g')} ({_f(d['gain_margin_db'], '.2f')} dB; "
        "python-control convention, < 1 = gain-reduction margin), "
        f"phase margin {_f(d['phase_margin'], '.2f')} deg{scope}"
    )
    if d["gain_margin"] is None and unresolved:
        reason = unresolved[0].removeprefix("Nyquist count not determined: ")
        margin_line = f"gain and phase margins not determined{scope}: {reason}"
    lines += [
        margin_line,
        "",
        "loop (proposed, L = C m-bar F / m)      GM       PM [deg]  wc [rad/s]  "
        "L closed                   whole loop",
    ]
    rows = zip(d["margins"]["proposed L"], d["margins"]["proposed L_full"], strict=True)
    for m, full in rows:
        where = m["label"].split(": ", 1)[-1]
        if coupled:
            where = where.replace(d["label"], "coupled arm")
            where = where.replace("(diagonal, SISO)", "alone (decoupled SISO)")
        inner = f"{'stable' if m['stable'] else 'UNSTABLE'} ({_nyquist(m)})"
        whole = f"{'stable' if full['stable'] else 'UNSTABLE'} ({_nyquist(full)})"
        numbers = (
            f"{_f(m['gain_margin'], '<8.4g')} {_f(m['phase_margin'], '<9.2f')} "
            f"{_f(m['gain_crossover'], '<11.4g')}"
        )
        if _undetermined(m):
            numbers = f"{'-':<8} {'-':<9} {'-':<11}"
        lines.append(f"  {where:<36} {numbers} {inner:<26} {whole}")
    lines.append(
        "  verdicts from each closed loop's poles: 'L closed' with tau_r frozen, 'whole loop' "
        "with computed torque" + ("; joint rows are the decoupled joint alone" if coupled else "")
    )
    header = "notch depth |e/tau_d(j w)| [rad/(N m)]   " + " ".join(f"{n:<13}" for n in names)
    lines += ["", header.rstrip()]
    columns = [[n for n in d["notch_depths"] if n["observer"] == name] for name in names]
    for row in zip(*columns, strict=True):
        cells = " ".join(
            f"{'exact 0' if n['exact_zero'] else format(n['magnitude'], '.3e'):<13}" for n in row
        )
        lines.append(f"  w = {row[0]['frequency']:<6g}                         {cells}".rstrip())
    lines += ["", "predicted steady-state error peak [rad], window " + _window(d)]
    for key, p in d["predicted_steady_state_error"].items():
        peaks = ", ".join(f"{x:.3g}" for x in p["peak"])
        both = ", ".join(f"{x:.3g}" for x in p["peak_with_reference"])
        lines.append(f"  {key:<22} disturbance: {peaks:<22} with reference: {both}")
    lines += ["", "inertia ratio m/m-bar (fast loop, sigma -> 0), " + d["inertia_ratio_scope"]]
    for j in d["inertia_ratio"]:
        lines.append(
            f"  joint {j['joint']}: actual {j['ratio']:.4f}, limit {_f(j['limit_nyquist'], '.6f')} "
            f"(Nyquist) / {_f(j['limit_eig_A_psi'], '.6f')} (eig A_psi), rel. diff "
            f"{_f(j['relative_agreement'], '.1e')}, mu/m-bar = {j['mu_over_m_bar']:.4g}"
        )
    lines.append(
        f"  max Re eig(A_psi) at (M, M-bar) = {d['a_psi_max_real_eig']:.4g}; "
        f"|sigma lambda_fast - eig(A_psi)| = {d['fast_pole_error']:.3g}"
    )
    if d["linear_time_response"] is not None:
        lines += ["", "linear time response at q* (coupled)   rms(q - q-bar)          ss max |e|"]
        for key, r in d["linear_time_response"].items():
            rms = ", ".join(f"{x:.3g}" for x in r["rms_diff_nominal"])
            ss = ", ".join(f"{x:.3g}" for x in r["ss_max_error"])
            lines.append(f"  {key:<36} {rms:<23} {ss}")
    lines += [f"note: {n}" for n in d["notes"]]
    if files:
        lines.append(f"wrote {len(files)} files to {Path(files[0]).parent}/")
    return "\n".join(lines)


def _nyquist(row: dict) -> str:
    """The Nyquist cross-check of a verdict (a margins row or a verdict), in words."""
    agrees = row["nyquist_agrees"]
    if agrees is None:
        return "Nyquist: not determined"
    if agrees:
        return "Nyquist agrees"
    z = row.get("closed_loop_rhp_poles", row.get("nyquist_closed_loop_rhp_poles"))
    return f"Nyquist DISAGREES: Z = {z}"


def _scale(r: dict) -> str:
    """One admissible scale in words."""
    if r["admissible"] is None:
        return "none: not even the nominal arm (s = 0) is stable"
    if r["inadmissible"] is None:
        return f"stable for every tested s up to {r['s_max']:.3g}"
    inside = "inside" if r["actual_stable"] else "OUTSIDE"
    return (
        f"s < {r['admissible']:.4g} (first pole crossing into Re >= 0, bracketed to "
        f"{r['rtol']:.0e}); the actual arm (s = 1) is {inside}"
    )


def _undetermined(m: dict[str, Any]) -> bool:
    """Whether the margins of a row could not be computed (NaN, ``None`` in JSON like an
    infinite margin): its contour did not resolve, and its notes say why."""
    return m["nyquist_count"] is None and m["gain_margin"] is None and bool(m["notes"])


def _f(x: float | None, spec: str) -> str:
    """Format a number; ``None`` (an infinite margin or limit in JSON) prints as ``inf``."""
    return format(float("inf") if x is None else x, spec)


def _window(d: dict) -> str:
    w = next(iter(d["predicted_steady_state_error"].values()))["window"]
    return f"[{w[0]:g}, {w[1]:g}] s"
