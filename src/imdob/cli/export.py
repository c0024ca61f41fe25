"""``imdob export``: the designed digital controller as files for the machine that runs the arm.

The scenario's observer (``--observer``, default ``proposed``) at the ``[digital]`` settings
(rate, discretization, delay, torque limits; the defaults of ``imdob digital`` without the
table) is written to ``--out DIR`` in each ``--format``: ``json`` (parameters, signals, units,
step equations, initial state), ``yaml`` (the parameters in a ros2_control layout) and ``c``
(a C99 header and source with ``imdob_controller_init`` and ``imdob_controller_step``, no
allocation). The host computes ``M_bar(q)`` and ``N_bar(q, q')`` each period with its own
dynamics library and passes them to the step. An observer without an exported step is refused
with one line naming what it lacks (exit 2).
"""

from __future__ import annotations

import argparse
from typing import Any

from imdob.cli.common import (
    CommandOutput,
    apply_design_options,
    load_scenario_from_args,
    output_folder,
)
from imdob.errors import InputError


def register(subparsers: Any, parents: list[argparse.ArgumentParser]) -> None:
    """Add the ``export`` subcommand."""
    from imdob.export.write import FORMATS

    parser = subparsers.add_parser(
        "export",
        parents=parents,
        help="write the digital controller as JSON, ros2_control YAML and C99 for the robot",
        description=__doc__.split("\n\n", 1)[1].replace("``", ""),
    )
    parser.add_argument(
        "--observer",
        metavar="NAME",
        default="proposed",
        help="observer to export (default: proposed)",
    )
    parser.add_argument(
        "--format",
        metavar="F",
        action="append",
        help=f"{FORMATS.help()}; repeat for several (default: all three)",
    )
    parser.add_argument("--out", metavar="DIR", help="folder to write the files in (required)")
    parser.add_argument("--sigma", metavar="S", help="0 < sigma < 1 (default: the scenario's)")
    parser.add_argument(
        "--alpha-poles", metavar="LIST", help="roots of p_alpha (write --alpha-poles=-1,-2,...)"
    )


def run(args: argparse.Namespace) -> CommandOutput:
    """Export the controller."""
    from imdob.export.design import export_controller
    from imdob.export.text import controller_text
    from imdob.export.write import FORMATS, export_texts, write_texts

    formats = list(dict.fromkeys(args.format or FORMATS.names))
    for name in formats:
        FORMATS.check(name)
    if args.out is None:
        raise InputError.rule("--out", "be given (the folder to write the files in)", None)
    scenario = apply_design_options(load_scenario_from_args(args), args)
    export = export_controller(scenario, args.observer, parameter="--observer")
    texts = export_texts(export, formats)
    folder = output_folder("--out", args.out, tuple(texts))
    assert folder is not None  # --out was checked above
    paths = [str(p) for p in write_texts(texts, folder)]
    text = "\n".join([controller_text(export), *(f"  wrote {path}" for path in paths)])
    p = export.parameters
    data = {
        "observer": export.observer,
        "n": export.n,
        "nu": export.nu,
        "method": p["method"],
        "sample_period": export.sample_period,
        "delay": export.delay,
        "spectral_radius": export.spectral_radius,
        "stable_at_rate": export.spectral_radius < 1.0,
        "formats": formats,
        "files": paths,
        "notes": list(export.notes),
    }
    return CommandOutput(data, text, tuple(paths))
