"""``imdob report``: the design report for a scenario (the main job).

A design that does not work is a result: the report is written (exit 0) and section 5 lists
each run that did not finish, with its status, time and reason. The report replaces only a
folder it wrote itself (:func:`imdob.report.build.check_replaceable`): ``--out`` naming a
folder with other files is refused with one line and exit 2 before any work, as is a scenario
whose grid or horizon the simulations cannot resolve. The folder is checked again at the
moment of replacing: a file added to it during the build is kept and the report refused (exit
2). ``--out`` naming a symbolic link is refused up front (give the folder it points to).
SIGINT and SIGTERM during the build remove the partial report and exit 130 ("interrupted").
"""

from __future__ import annotations

import argparse
import sys

from imdob.cli.common import CommandOutput, load_scenario_from_args, output_folder
from imdob.errors import InputError, require_positive
from imdob.scenario.expressions import parse_expression
from imdob.simulation.integrators import DEFAULT_MAX_SECONDS


def register(
    subparsers: argparse._SubParsersAction, parents: list[argparse.ArgumentParser]
) -> None:
    """Add the ``report`` subcommand."""
    parser = subparsers.add_parser(
        "report",
        parents=parents,
        help="write the design report (report.md, report.html, results.json, figures/)",
        description="Run every analysis for the scenario and write the design report. The "
        "report is built in a temporary folder and moved into place only when complete; it "
        "replaces only a folder an earlier report wrote.",
    )
    parser.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="output folder: new, empty or written by an earlier report (default: "
        "reports/<scenario name>/, reports/paper/ for the paper)",
    )
    parser.add_argument(
        "--max-seconds",
        metavar="S",
        default=f"{DEFAULT_MAX_SECONDS:g}",
        help="wall-time budget of each simulation [s]; a run that uses it up is reported as "
        f"stopped (default {DEFAULT_MAX_SECONDS:g})",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


def run(args: argparse.Namespace) -> CommandOutput:
    """Build the report; progress goes to stderr unless ``--quiet``."""
    from imdob.report.build import build_report

    scenario = load_scenario_from_args(args)
    max_seconds = require_positive(
        "--max-seconds", parse_expression("--max-seconds", args.max_seconds)
    )
    out = output_folder("--out", args.out)
    if out is not None and out.name in ("", ".."):  # the report replaces the directory it names
        raise InputError.rule("--out", "name a directory (not '.', '..' or '/')", args.out)

    def progress(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    result = build_report(
        scenario,
        out,
        command_line=args.command_line,
        progress=None if args.quiet else progress,
        max_seconds=max_seconds,
    )
    text = (
        f"report written to {result.out_dir}/ ({len(result.files)} files, "
        f"{result.total_seconds:.1f} s)"
    )
    return CommandOutput(data=result.to_dict(), text=text)
