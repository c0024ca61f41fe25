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
    parser.add_argument(
        "--sigma", metavar="S", help="override observer.internal_model.sigma, 0 < S < 1"
    )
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
    from imdob.loop.text import loop_text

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
    text = loop_text(result)
    if files:
        text += f"\nwrote {len(files)} files to {Path(files[0]).parent}/"
    return CommandOutput(data=data, text=text, files=tuple(files))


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
