"""The design report: one command from a scenario to ``report.md``, ``report.html``,
``results.json`` and ``figures/*.png``.

Each stage calls one capability's public function, keeps its result object, and turns it
into document blocks (:mod:`imdob.report.document`), JSON data and figures; nothing is recomputed
for presentation. The summary at the top (:mod:`imdob.report.summary`) is made last, from the
result objects the sections left in their shared ``context``, and placed before section 1.

Writing never loses a user's file. The report replaces only a folder it wrote itself: the
target must be new, empty, or a folder an earlier report wrote, marked by the file
:data:`MARKER` that lists what it wrote and holding nothing else; anything else is refused
before any work (:class:`~imdob.errors.InputError`), and so is a target that is a symbolic
link. The check is made again at the moment of replacing, and once more on the old folder
after it has been moved aside, so a file a user adds while the report is built is kept (the
old folder is put back and the report refused). The report is built in a hidden temporary
folder beside the target (created with the umask's permissions) and moved into place only when
every stage has succeeded, so a failing stage leaves the previous report untouched. A SIGINT
or SIGTERM during the build removes the temporary folder (SIGTERM is turned into
:class:`Terminated`, a :class:`KeyboardInterrupt`, while the report is built, and the previous
handler is restored after); the two renames that put the new folder in place, and the removal
of the old one, run with both signals held back until they are done.
"""

from __future__ import annotations

import contextlib
import json
import platform
import secrets
import shutil
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from imdob._display import Display, Displayed
from imdob._io import Terminated, signals_deferred, signals_held, sigterm_raises
from imdob._json import to_jsonable
from imdob._version import __version__
from imdob.digital.analysis import scenario_settings
from imdob.digital.simulate import check_sampled_data
from imdob.errors import InputError, ReportError
from imdob.report.document import (
    Block,
    Code,
    Heading,
    Image,
    Paragraph,
    Table,
    to_html,
    to_markdown,
)
from imdob.report.sections import SECTIONS, SectionOutput
from imdob.report.summary import SUMMARY_HEADING, report_summary
from imdob.scenario.model import Scenario
from imdob.simulation.integrators import DEFAULT_MAX_SECONDS
from imdob.simulation.simulate import check_resolution

ProgressCallback = Callable[[str], None]

__all__ = [
    "MARKER",
    "ReportResult",
    "Terminated",
    "build_report",
    "check_replaceable",
    "check_runs",
    "default_out_dir",
]

#: The file that marks a folder as written by ``imdob report``; it lists the files written.
MARKER = ".imdob-report"
_MARKER_HEAD = (
    "# Written by imdob report. The next `imdob report` to this folder replaces it as long as\n"
    "# it holds only the files listed here; add a file of your own and it is refused instead.\n"
)


@dataclass(frozen=True, repr=False)
class ReportResult(Displayed):
    """Where the report was written, how long each stage took, and the figures it saved (by
    file stem, as drawn: for checking them; not in :meth:`to_dict`)."""

    out_dir: Path
    files: tuple[str, ...]
    stage_seconds: dict[str, float] = field(default_factory=dict)
    figures: dict[str, Figure] = field(default_factory=dict, repr=False, compare=False)

    @property
    def total_seconds(self) -> float:
        """The stages' seconds summed [s]."""
        return sum(self.stage_seconds.values())

    def _display(self) -> Display:
        return f"report in {self.out_dir}", [
            ("report", self.out_dir / "report.html"),
            ("files", len(self.files)),
            ("seconds per stage", self.stage_seconds),
        ]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "out_dir": str(self.out_dir),
            "files": list(self.files),
            "stage_seconds": dict(self.stage_seconds),
            "total_seconds": self.total_seconds,
        }


def default_out_dir(scenario: Scenario) -> Path:
    """``reports/<scenario name>/`` (``reports/paper/`` for the paper scenario)."""
    return Path("reports") / scenario.name


def build_report(
    scenario: Scenario,
    out_dir: str | Path | None = None,
    *,
    command_line: str = "",
    progress: ProgressCallback | None = None,
    max_seconds: float = DEFAULT_MAX_SECONDS,
) -> ReportResult:
    """Run every stage and write the report atomically.

    Parameters
    ----------
    scenario : Scenario
        The study.
    out_dir : str or Path, optional
        Target folder; default :func:`default_out_dir`. It must not exist, be empty, or be a
        folder an earlier report wrote (module docstring).
    command_line : str
        The command that produced the report, quoted in the reproducibility section.
    progress : callable, optional
        Called with one line per stage (name and elapsed time).
    max_seconds : float
        Wall-time budget of each simulation [s] (a run that uses it up is reported as
        stopped).

    Returns
    -------
    ReportResult

    Raises
    ------
    InputError
        A target folder the report may not replace, or a scenario whose grid or horizon the
        simulations cannot resolve; checked before any work, nothing is written.
    ReportError
        A stage failed; nothing was written to ``out_dir``.
    Terminated
        SIGTERM during the build; nothing was written to ``out_dir``.
    """
    target = Path(out_dir) if out_dir is not None else default_out_dir(scenario)
    check_replaceable(target)
    check_runs(scenario)
    with sigterm_raises():
        return _build(scenario, target, command_line, progress, {"max_seconds": max_seconds})


def check_runs(scenario: Scenario) -> None:
    """Refuse a scenario whose runs over time the sections cannot resolve, before any work: the
    rules of :mod:`imdob.scenario.resolution` for the closed loop with every observer (the
    observers' and time-domain sections) and for the sampled-data runs at the scenario's
    digital settings (section 6).

    Parameters
    ----------
    scenario : Scenario

    Raises
    ------
    InputError
        One line naming the parameter, its value and the rule.
    """
    for observer in scenario.observers:
        check_resolution(scenario, observer)
    check_sampled_data(scenario, scenario_settings(scenario)[0], scenario.t_final)


def _build(
    scenario: Scenario,
    target: Path,
    command_line: str,
    progress: ProgressCallback | None,
    simulate_options: dict[str, Any],
) -> ReportResult:
    tmp: Path | None = None
    parents: list[Path] = []  # folders made for the target (``reports/``): removed on failure
    try:
        with signals_held():  # a signal right after the folder exists still finds ``tmp`` set
            tmp = _temporary_folder(target, parents)
        (tmp / "figures").mkdir()
        blocks, results, seconds, figures, context = _run_stages(
            scenario, tmp, progress, simulate_options
        )
        summary_blocks, lines = report_summary(scenario, context)
        blocks[2:2] = [Heading(SUMMARY_HEADING, 2), *summary_blocks]
        results = {"summary": [line.to_dict() for line in lines], **results}
        started = time.perf_counter()
        blocks += _reproducibility(command_line, seconds)
        results["reproducibility"] = {
            "versions": _versions(),
            "command_line": command_line,
            "stage_seconds": seconds,
        }
        title = f"imdob design report: {scenario.name}"
        (tmp / "report.md").write_text(to_markdown(blocks), encoding="utf-8")
        (tmp / "report.html").write_text(to_html(blocks, tmp, title), encoding="utf-8")
        (tmp / "results.json").write_text(
            json.dumps(to_jsonable(results), indent=2, allow_nan=False) + "\n", encoding="utf-8"
        )
        seconds["write"] = time.perf_counter() - started
        written = sorted(str(p.relative_to(tmp)) for p in tmp.rglob("*") if p.is_file())
        (tmp / MARKER).write_text(_MARKER_HEAD + "".join(f"{f}\n" for f in written), "utf-8")
        files = tuple(sorted([*written, MARKER]))
        with signals_deferred():  # held in whichever thread they reach, acted on after
            _replace_dir(tmp, target)
    except BaseException:
        with signals_held():
            if tmp is not None:
                shutil.rmtree(tmp, ignore_errors=True)
            for folder in reversed(parents):
                with contextlib.suppress(OSError):
                    folder.rmdir()  # only if still empty
        raise
    return ReportResult(target, files, seconds, figures)


def check_replaceable(target: Path) -> None:
    """Refuse a target folder the report may not replace (before any work is done).

    Parameters
    ----------
    target : Path
        The report's folder.

    Raises
    ------
    InputError
        ``target`` is a symbolic link or a file, or a folder holding anything an earlier
        report did not write (no :data:`MARKER`, or an entry the marker does not list).
    """
    if target.is_symlink():
        raise InputError(
            f"--out must not be a symbolic link, got {str(target)!r} (it points to "
            f"{str(target.resolve())!r}: give that folder, which the report then replaces)"
        )
    if not target.exists():
        return
    if not target.is_dir():
        raise InputError.rule("--out", "be a folder", str(target))
    try:
        entries = sorted(p.name for p in target.iterdir())
        if entries and MARKER not in entries:
            raise InputError(
                f"--out must be a new or empty folder, or one an earlier imdob report wrote "
                f"(it holds {MARKER}), got {str(target)!r}: it holds {len(entries)} entries "
                f"of its own (first {entries[0]!r}), which the report would remove"
            )
        if not entries:
            return
        listed = {
            line
            for line in (target / MARKER).read_text("utf-8").splitlines()
            if line and not line.startswith("#")
        }
        allowed = listed | {MARKER} | {str(Path(f).parent) for f in listed}
        foreign = sorted(
            rel for p in target.rglob("*") if (rel := str(p.relative_to(target))) not in allowed
        )
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"--out must be a readable folder, got {str(target)!r}: {exc}") from None
    if foreign:
        raise InputError(
            f"--out must hold only what an earlier imdob report wrote (listed in {MARKER}), got "
            f"{str(target)!r}: {foreign[0]!r} is not the report's, and the report would remove it"
        )


def _run_stages(
    scenario: Scenario,
    tmp: Path,
    progress: ProgressCallback | None,
    simulate_options: dict[str, Any],
) -> tuple[list[Block], dict[str, Any], dict[str, float], dict[str, Figure], dict[str, Any]]:
    """Every section in order: the document blocks, the ``results.json`` data, the seconds
    per stage, the figures, and the ``context`` of typed results the sections left."""
    blocks: list[Block] = [
        Heading(f"Design report: {scenario.name}", 1),
        Paragraph(
            f"{scenario.description or 'Scenario ' + scenario.name}. Generated by imdob "
            f"{__version__}. Every number below is also in `results.json`; every figure is in "
            "`figures/`."
        ),
    ]
    results: dict[str, Any] = {"scenario": scenario.to_dict()}
    seconds: dict[str, float] = {}
    figures: dict[str, Figure] = {}
    context: dict[str, Any] = {"simulate_options": simulate_options}
    t0 = time.perf_counter()
    for key, title, build in SECTIONS:
        if progress:
            progress(f"[{time.perf_counter() - t0:6.1f} s] {title} ...")
        started = time.perf_counter()
        try:
            section: SectionOutput = build(scenario, context)
        except Exception as exc:
            raise ReportError(title, f"{type(exc).__name__}: {exc}") from exc
        blocks.append(Heading(title, 2))
        for block in section.blocks:
            blocks.append(block)
        for name, figure in section.figures.items():
            figure.savefig(tmp / "figures" / f"{name}.png", dpi=110)
            figures[name] = figure
        if key != "scenario":
            results[key] = section.data
        seconds[key] = time.perf_counter() - started
    if progress:
        progress(f"[{time.perf_counter() - t0:6.1f} s] writing report")
    missing = [b.path for b in blocks if isinstance(b, Image) and not (tmp / b.path).is_file()]
    if missing:
        raise ReportError("figures", f"referenced but not written: {', '.join(missing)}")
    return blocks, results, seconds, figures, context


def _reproducibility(command_line: str, seconds: dict[str, float]) -> list[Block]:
    versions = _versions()
    return [
        Heading("9. Reproducibility", 2),
        Table(("package", "version"), tuple((k, v) for k, v in versions.items())),
        Paragraph("Command line:"),
        Code(command_line or "imdob report"),
        Table(
            ("stage", "wall time [s]"),
            tuple((k, f"{v:.2f}") for k, v in seconds.items()),
            caption="Wall time per stage on the machine that produced this report "
            "(the writing stage is timed after this table is made and is in results.json).",
        ),
    ]


def _versions() -> dict[str, str]:
    import control
    import matplotlib
    import numpy
    import scipy
    import sympy

    return {
        "imdob": __version__,
        "python": platform.python_version(),
        "python-control": control.__version__,
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "sympy": sympy.__version__,
        "matplotlib": matplotlib.__version__,
        "platform": f"{platform.system()} {platform.machine()}",
        "executable": Path(sys.executable).name,
    }


def _temporary_folder(target: Path, parents: list[Path]) -> Path:
    """A fresh hidden folder beside ``target`` (same file system, so the final move is a rename),
    with the permissions the umask gives a new folder; the missing folders above ``target``
    are made and appended to ``parents`` (outermost first)."""
    try:
        for folder in reversed([p for p in target.parents if not p.exists()]):
            try:
                folder.mkdir()
            except FileExistsError:
                continue
            parents.append(folder)
        return _fresh_folder(target.parent, f".{target.name}.")
    except OSError as exc:
        raise InputError(
            f"--out must be a writable folder, got {str(target)!r}: {exc.strerror}"
        ) from None


def _fresh_folder(parent: Path, prefix: str) -> Path:
    """``parent/<prefix><random>``, created (mode ``0o777`` less the umask)."""
    while True:
        path = parent / f"{prefix}{secrets.token_hex(4)}"
        try:
            path.mkdir()
        except FileExistsError:
            continue
        return path


def _replace_dir(new: Path, target: Path) -> None:
    """Move ``new`` to ``target``, replacing an existing folder with two renames.

    The check of :func:`check_replaceable` is made again here, at the moment of replacing,
    and once more on the old folder after it has been moved aside (nothing can be added to it
    through ``target`` any more): a file a user added to ``target`` while the report was being
    built puts the old folder back as it was and refuses (:class:`InputError`), nothing lost.
    """
    check_replaceable(target)
    if not target.exists():
        try:
            new.rename(target)
            return
        except OSError:  # created in the meantime: replace it only if it may be replaced
            check_replaceable(target)
    old = _fresh_folder(target.parent, f".{target.name}.old.")
    target.rename(old)  # onto the empty folder just made
    try:
        check_replaceable(old)
    except InputError:
        try:
            old.rename(target)
            where = "it was left as it was"
        except OSError:  # ``target`` was made again meanwhile: keep the old folder beside it
            where = f"its previous content is in {str(old)!r}"
        raise InputError(
            f"--out must hold only what an earlier imdob report wrote, got {str(target)!r}: "
            f"something was added to it while the report was being built; {where} and the "
            "new report was not written"
        ) from None
    new.rename(target)
    shutil.rmtree(old, ignore_errors=True)
