"""``imdob campaign FILE --out DIR``: a campaign of cases over a scenario, run on Dask.

The campaign file (:mod:`imdob.campaign.spec`) gives grid and random axes over a scenario;
every case is a row of ``DIR/results.csv``, written as cases finish; the summary report
(``DIR/report.md``, ``report.html``) follows when every case is in. By default the cases run on
a local cluster of worker processes (``--workers N``, default one per core), whose dashboard
address is printed on stderr; ``--scheduler`` or ``--scheduler-file`` use a running Dask
scheduler instead. ``--resume`` continues an interrupted campaign (or starts it, if DIR holds
none). Needs the ``campaign`` extra (``pip install 'imdob[campaign]'``).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from pathlib import Path
from typing import Any

from imdob.cli.common import CommandOutput, output_folder
from imdob.scenario.expressions import parse_integer


def register(subparsers: Any, parents: list[argparse.ArgumentParser]) -> None:
    """Add the ``campaign`` subcommand."""
    from imdob.campaign.spec import EXAMPLE

    parser = subparsers.add_parser(
        "campaign",
        parents=parents,
        help="run a campaign of cases (grid and random axes) on Dask and write its report",
        description=__doc__.splitlines()[0].replace("``", "") + " --scenario FILE replaces the "
        "campaign file's scenario.",
        epilog="A campaign file (every key optional; axis names as `imdob scenario` prints "
        "them):\n\n" + EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("file", metavar="FILE", help="campaign TOML file")
    parser.add_argument(
        "--out",
        metavar="DIR",
        required=True,
        help="results folder (results.csv, report.md, report.html, ...)",
    )
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler",
        metavar="ADDR",
        help="address of a running Dask scheduler, e.g. tcp://host:8786",
    )
    where.add_argument(
        "--scheduler-file",
        metavar="F",
        help="scheduler file of a running Dask scheduler (as dask-jobqueue writes)",
    )
    where.add_argument(
        "--workers",
        metavar="N",
        help="worker processes of the local cluster (default: one per core; at most 4 per core)",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the campaign in DIR (start it if DIR holds none)",
    )
    parser.add_argument(
        "--yes", action="store_true", help="run a campaign of more than 1 000 000 cases"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


def run(args: argparse.Namespace) -> CommandOutput:
    """Check everything, run the cases left, write the report when every case is in."""
    from imdob.campaign import execute, store
    from imdob.campaign.runner import columns
    from imdob.campaign.spec import MAX_CASES, load_campaign

    workers = None if args.workers is None else parse_integer("--workers", args.workers, low=1)
    execute.check_workers(workers)
    # the cases are counted before the grid is built (spec.load_campaign)
    campaign = load_campaign(args.file, args.scenario, max_cases=None if args.yes else MAX_CASES)
    out = output_folder("--out", args.out)
    assert out is not None  # --out is required
    table_columns = columns(campaign)
    # checked before anything is written, then again under the folder's lock
    first = store.inspect_folder(out, campaign.fingerprint, table_columns, resume=args.resume)
    if len(first.done) < campaign.cases:
        execute.require_dask()
    with store.locked_folder(out) as created:
        try:
            state = store.inspect_folder(
                out, campaign.fingerprint, table_columns, resume=args.resume
            )
            return _run(args, campaign, out, table_columns, state, workers)
        except BaseException:
            if created:  # a folder this run made and left empty goes again
                with contextlib.suppress(OSError):
                    out.rmdir()
            raise


def _run(
    args: argparse.Namespace,
    campaign: Any,
    out: Path,
    table_columns: Any,
    state: Any,
    workers: int | None,
) -> CommandOutput:
    """The campaign's cases and report, with the folder locked and checked."""
    from imdob.campaign import execute, store
    from imdob.campaign.report import write_report
    from imdob.campaign.summary import summarize
    from imdob.campaign.text import campaign_text

    printer = _ProgressPrinter(None if args.quiet else sys.stderr)
    printer.done = len(state.done)
    try:
        if len(state.done) < campaign.cases:
            execute.require_dask()
            with execute.connect(
                scheduler=args.scheduler, scheduler_file=args.scheduler_file, workers=workers
            ) as cluster:
                if cluster.dashboard is not None:
                    printer.say(f"dashboard {cluster.dashboard}")
                printer.say(
                    f"{campaign.cases - len(state.done)} cases to run on {cluster.description}"
                )
                result = execute.run_campaign(campaign, state, cluster, progress=printer)
        else:
            result = execute.run_campaign(campaign, state, None)
    except KeyboardInterrupt:
        printer.say(
            f"interrupted: {printer.done} of {campaign.cases} cases are in "
            f"{out / store.RESULTS}; continue with --resume"
        )
        raise
    table = store.load_table(out / store.RESULTS, table_columns)
    summary = summarize(campaign, table, out)
    files = write_report(
        campaign, summary, result, command_line=args.command_line, previous=state.files
    )
    data = {"campaign": campaign.name, **result.to_dict(), "files": [str(out / f) for f in files]}
    text = "\n".join(
        [
            campaign_text(campaign, result, summary),
            f"  results {out / store.RESULTS}",
            f"  report  {out / 'report.md'}, {out / 'report.html'}",
        ]
    )
    return CommandOutput(data=data, text=text, files=tuple(data["files"]))


class _ProgressPrinter:
    """Progress lines on ``stream`` (``None``: silent), at most one a second and the last."""

    def __init__(self, stream: Any) -> None:
        self.stream = stream
        self.done = 0
        self._last = 0.0

    def say(self, line: str) -> None:
        if self.stream is not None:
            print(f"imdob campaign: {line}", file=self.stream, flush=True)

    def __call__(self, progress: Any) -> None:
        self.done = progress.done
        now = time.monotonic()
        if now - self._last >= 1.0 or progress.done == progress.total:
            self._last = now
            self.say(progress.line())
