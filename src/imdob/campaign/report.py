"""The campaign report: ``report.md``, ``report.html``, ``summary.json``, ``figures/``, ``cases/``.

Built from a :class:`~imdob.campaign.summary.CampaignSummary` with the document model of the
design report (:mod:`imdob.report.document`), so it reads and looks like ``imdob report``:
Markdown with relative image links, and one self-contained HTML page. ``cases/`` holds a
complete scenario file for each worst case, which ``imdob simulate --scenario`` runs as it ran
in the campaign. Every file is written atomically; files an earlier report of the same
campaign wrote and this one does not are removed (never any other file).
"""

from __future__ import annotations

import io
import json
import platform
import shlex
from collections.abc import Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from imdob._io import write_atomic, write_text_atomic
from imdob._json import to_jsonable
from imdob._version import __version__
from imdob.campaign.cases import case_at, case_name
from imdob.campaign.execute import ExecutionResult
from imdob.campaign.keys import apply_values
from imdob.campaign.runner import STATUSES
from imdob.campaign.spec import Campaign
from imdob.campaign.store import MANIFEST, RESULTS, update_manifest
from imdob.campaign.summary import WORST_METRIC, CampaignSummary, quantile_rows
from imdob.errors import InputError
from imdob.report.document import (
    Block,
    BulletList,
    Code,
    Heading,
    Image,
    Paragraph,
    Table,
    to_html,
    to_markdown,
)
from imdob.scenario.toml_text import scenario_toml

_MEANING = {
    "ok": "every output finished",
    "failed": "the simulation did not finish (diverged or the solver gave up)",
    "invalid": "the case's values together break a scenario rule",
    "error": "an analysis raised an error",
    "lost": "every worker that ran the case died",
}


def write_report(
    campaign: Campaign,
    summary: CampaignSummary,
    execution: ExecutionResult,
    *,
    command_line: str = "",
    previous: Sequence[str] = (),
) -> tuple[str, ...]:
    """Write the report into the campaign's folder.

    Parameters
    ----------
    campaign : Campaign
        The campaign.
    summary : CampaignSummary
        From :func:`~imdob.campaign.summary.summarize`.
    execution : ExecutionResult
        The run that completed it (where, how long).
    command_line : str
        The command, quoted in the reproducibility section.
    previous : sequence of str
        Files (relative) the campaign wrote before: the stale ones among them are removed.

    Returns
    -------
    tuple of str
        Every file of the campaign in its folder, relative to it.
    """
    out = execution.out_dir
    mine = set(previous)
    figures: dict[str, bytes] = {}
    for stem, figure in summary.plot().items():
        buffer = io.BytesIO()
        figure.savefig(buffer, format="png", dpi=110)
        figures[f"figures/{stem}.png"] = buffer.getvalue()
    cases: dict[str, str] = {}
    for worst in summary.worst:
        case = case_at(campaign, worst.case)
        mapping = apply_values(campaign.mapping, case.parameters)
        mapping["name"] = case_name(campaign, worst.case)
        comment = (
            f"Case {worst.case} of campaign {campaign.name} ({worst.status}), as it ran.\n"
            f"Run it with: {worst.command}"
        )
        cases[f"cases/case-{worst.case}.toml"] = scenario_toml(mapping, comment)
    planned = [*figures, *cases, "report.md", "report.html", "summary.json"]
    # a name the campaign has not written before must be free; the manifest lists every
    # planned name before the first write, so an interrupted write is the campaign's own
    for name in planned:
        if name not in mine and (out / name).exists():
            raise _appeared(out, name)
    update_manifest(out, files=sorted({MANIFEST, RESULTS, *previous, *planned}))
    written: list[str] = []
    try:
        for name, data in figures.items():
            written.append(_write_bytes(out, name, data, mine))
        for name, text in cases.items():
            written.append(_write_text(out, name, text, mine))
        blocks = _blocks(campaign, summary, execution, command_line)
        title = f"imdob campaign report: {campaign.name}"
        written.append(_write_text(out, "report.md", to_markdown(blocks), mine))
        written.append(_write_text(out, "report.html", to_html(blocks, out, title), mine))
        record = {
            "campaign": campaign.to_dict(),
            "execution": execution.to_dict(),
            **summary.to_dict(),
        }
        text = json.dumps(to_jsonable(record), indent=1, allow_nan=False) + "\n"
        written.append(_write_text(out, "summary.json", text, mine))
    except FileExistsError as exc:  # a user's file that appeared meanwhile is kept
        update_manifest(out, files=sorted({MANIFEST, RESULTS, *previous, *written}))
        raise _appeared(out, str(Path(exc.filename).relative_to(out))) from None
    files = sorted({MANIFEST, RESULTS, *written})
    for stale in set(previous) - set(files):
        if stale.startswith(("figures/", "cases/")):
            (out / stale).unlink(missing_ok=True)
    update_manifest(out, files=files)
    return tuple(files)


def _appeared(out: Path, name: str) -> InputError:
    return InputError(
        f"--out must hold only the campaign's own files, got {str(out)!r} with {name!r}, "
        "which appeared while the campaign ran (it was left alone; the results are in "
        f"{RESULTS}: move the file and run again with --resume to write the report)"
    )


def _write_text(out: Path, name: str, text: str, mine: set[str]) -> str:
    (out / name).parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / name, text, may_replace=lambda _p: name in mine)
    return name


def _write_bytes(out: Path, name: str, data: bytes, mine: set[str]) -> str:
    (out / name).parent.mkdir(parents=True, exist_ok=True)
    write_atomic(
        out / name,
        lambda stream: stream.write(data),
        binary=True,
        may_replace=lambda _p: name in mine,
    )
    return name


# ---------------------------------------------------------------------------- blocks
def _blocks(
    campaign: Campaign, summary: CampaignSummary, execution: ExecutionResult, command_line: str
) -> list[Block]:
    base = campaign.scenario
    blocks: list[Block] = [
        Heading(f"Campaign report: {campaign.name}", 1),
        Paragraph(
            f"{campaign.description or 'Campaign ' + campaign.name}. Generated by imdob "
            f"{__version__}. Every case is a row of `results.csv`; every number below is also "
            "in `summary.json`, every figure in `figures/`."
        ),
        Heading("1. Campaign", 2),
        Paragraph(
            f"Base scenario `{base.name}` ({base.description or 'no description'}): "
            f"{campaign.grid_points} grid points x {campaign.samples} random draws x "
            f"{len(campaign.controllers)} controller(s) ({', '.join(campaign.controllers)}) = "
            f"**{campaign.cases} cases**, campaign seed {campaign.seed}. Outputs: "
            f"{', '.join(campaign.outputs)}, with the status, reason and wall time of each "
            "case. Draw k is the same perturbed arm at every grid point and for every "
            "controller, so differences over the grid are the design's, not the draws'."
        ),
    ]
    axes = [(a.key, "grid", a.describe()) for a in campaign.grid]
    axes += [(a.key, "random", a.describe()) for a in campaign.random]
    if axes:
        blocks.append(Table(("axis", "kind", "values"), tuple(axes), caption="Axes"))
    blocks.append(
        Table(
            ("status", "cases", "meaning"),
            tuple(
                (s, str(summary.status_counts.get(s, 0)), _MEANING[s])
                for s in STATUSES
                if s in summary.status_counts
            ),
            caption=f"Cases by status ({summary.done} of {summary.total} in the table)",
        )
    )
    if summary.reasons:
        blocks.append(
            Table(
                ("reason", "cases"),
                tuple((r, str(n)) for r, n in summary.reasons),
                caption="Most frequent reasons of cases that are not ok (failure times left out)",
            )
        )
    missing = "sensor-noise seeds (the simulation has no measurement noise)"
    if "sample_period" not in campaign.outputs:
        missing += ' and the digital sample-period limit (outputs = [..., "sample_period"])'
    blocks.append(Paragraph(f"Not collected: {missing}."))
    blocks += _figure_section(
        "2. Error and sample period over the grid",
        summary.maps,
        "No grid axis, or no finished case: no map.",
    )
    blocks += _figure_section(
        "3. Stability regions", summary.stability, "No grid axis: no stability map."
    )
    blocks.append(Heading("4. Monte Carlo distributions", 2))
    if summary.distributions:
        blocks.append(
            Table(
                ("output", "controller", "n", "min", "5%", "25%", "50%", "75%", "95%", "max"),
                tuple(quantile_rows(summary.distributions)),
                caption="Quantiles over the cases with a value (all grid points together; a "
                "simulation that did not finish has no error)",
            )
        )
        blocks += [
            Image(f"figures/distribution_{d.name}_{d.controller}.png", d.title)
            for d in summary.distributions
        ]
    else:
        blocks.append(Paragraph("No random axis: no distribution."))
    blocks += _worst_section(summary)
    blocks += _reproducibility(campaign, execution, command_line)
    return blocks


def _figure_section(title: str, maps: Sequence[Any], empty: str) -> list[Block]:
    blocks: list[Block] = [Heading(title, 2)]
    if not maps:
        return [*blocks, Paragraph(empty)]
    prefix = "map" if title.startswith("2.") else "stability"  # as CampaignSummary.plot names
    for m in maps:
        blocks.append(
            Image(
                f"figures/{prefix}_{m.name}_{m.controller}.png",
                f"{m.title}, {m.controller}: {m.statistic} in each cell",
            )
        )
    return blocks


def _worst_section(summary: CampaignSummary) -> list[Block]:
    blocks: list[Block] = [Heading("5. Worst cases", 2)]
    if not summary.worst:
        return [*blocks, Paragraph("No case to list.")]
    blocks.append(
        Paragraph(
            f"The finished cases with the largest steady-state error (`{WORST_METRIC}`: max "
            "|qd - q| over the second half of the horizon, worst joint; the rms error over the "
            "whole horizon would rank them by the start-up transient, nearly the same for every "
            "case), then the first cases that are not ok. Each has a complete scenario file in "
            "`cases/`; the command under it runs the case again."
        )
    )
    blocks.append(
        Table(
            ("case", "controller", "status", f"`{WORST_METRIC}` [rad]", "reason"),
            tuple(
                (
                    str(w.case),
                    w.controller,
                    w.status,
                    "-" if w.value is None else f"{w.value:.4g}",
                    w.reason or "-",
                )
                for w in summary.worst
            ),
        )
    )
    for w in summary.worst:
        blocks.append(Heading(f"Case {w.case}", 3))
        blocks.append(
            BulletList(
                tuple(f"`{k} = {v}`" for k, v in w.parameters.items()) or ("no axis values",)
            )
        )
        blocks.append(Code(w.command))
    return blocks


def _reproducibility(
    campaign: Campaign, execution: ExecutionResult, command_line: str
) -> list[Block]:
    versions = {"imdob": __version__, "python": platform.python_version()}
    for package in ("numpy", "scipy", "control", "matplotlib", "dask", "distributed"):
        try:
            versions[package] = version(package)
        except PackageNotFoundError:
            versions[package] = "not installed"
    versions["platform"] = f"{platform.system()} {platform.machine()}"
    e = execution
    efficiency = "-" if e.efficiency is None else f"{e.efficiency:.1%}"
    return [
        Heading("6. Reproducibility", 2),
        Paragraph("Command line (the last run; `--resume` continues an interrupted one):"),
        Code(
            command_line
            or shlex.join(["imdob", "campaign", str(campaign.source), "--out", str(e.out_dir)])
        ),
        Paragraph(f"Campaign file `{campaign.source}`:"),
        Code(campaign.text, "toml"),
        Table(("package", "version"), tuple(versions.items())),
        Table(
            ("run", "value"),
            (
                ("cluster", e.cluster),
                ("cases run in the last run", str(e.ran)),
                ("tasks", str(e.tasks)),
                ("wall time [s]", f"{e.seconds:.1f}"),
                ("share of worker time in cases", efficiency),
            ),
            caption="The last run (a resumed campaign ran in several)",
        ),
    ]
