"""The results folder of a campaign: which files are its own, the results table, resuming.

A campaign writes only these names in its folder (``--out DIR``), and refuses to start in a
folder where any of them exists without being its own:

``campaign.json``
    The manifest: what kind of folder this is, the campaign's fingerprint, its columns, the
    campaign file's text, and the files written so far.
``results.csv``
    One row per case, appended as cases finish (each batch one write, flushed and synced), so
    an interrupted campaign loses at most the rows being written; a torn last line is dropped
    on ``--resume``. When every case is in, the table is rewritten in case order. Empty cells
    are missing values (NaN in pandas); floats are written to round-trip exactly.
``summary.json``, ``report.md``, ``report.html``, ``figures/``, ``cases/``
    The summary report (:mod:`imdob.campaign.report`).

CSV and not Parquet: pandas reads the file with ``pandas.read_csv`` and no extra package; a
row is on disk the moment its batch finishes, with no writer to close; a campaign of a million
cases and about 40 columns is some hundreds of MB, read in seconds. Parquet would need pyarrow
(170 MB installed) for files that are written in pieces and read once.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections import Counter
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from imdob._io import write_text_atomic
from imdob._version import __version__
from imdob.errors import InputError

MANIFEST = "campaign.json"
RESULTS = "results.csv"
#: Files and folders of the summary report.
REPORT_NAMES = ("summary.json", "report.md", "report.html", "figures", "cases")
#: Every name a campaign writes in its folder.
OWN_NAMES = (MANIFEST, RESULTS, *REPORT_NAMES)
_KIND = "imdob campaign"
KINDS = ("int", "float", "str", "bool")


@dataclass(frozen=True)
class Column:
    """One column of the results table: name, value kind and what it holds."""

    name: str
    kind: str
    description: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise InputError.rule("Column.kind", f"be one of {', '.join(KINDS)}", self.kind)

    def format(self, value: Any) -> str:
        """The CSV cell of ``value`` (``""`` for a missing value)."""
        if value is None:
            return ""
        if self.kind == "float":
            v = float(value)
            return "" if math.isnan(v) else repr(v)
        if self.kind == "bool":
            return "True" if value else "False"
        if self.kind == "int":
            return str(int(value))
        return " ".join(str(value).split())  # one physical line per row

    def parse(self, text: str) -> Any:
        """The value of a CSV cell (``None`` for an empty one)."""
        if text == "":
            return None
        if self.kind == "float":
            return float(text)
        if self.kind == "int":
            return int(text)
        if self.kind == "bool":
            if text not in ("True", "False"):
                raise ValueError(text)
            return text == "True"
        return text


@dataclass(frozen=True, eq=False)
class Table:
    """The results table: one array per column, rows in file order.

    Numbers (``int``, ``float``, ``bool`` as 0/1) are float arrays with NaN for a missing
    value; text columns are object arrays of ``str`` (``""`` when missing).
    """

    columns: tuple[Column, ...]
    data: dict[str, np.ndarray] = field(repr=False)

    def __len__(self) -> int:
        return int(self.data["case"].size) if "case" in self.data else 0

    def column(self, name: str) -> np.ndarray:
        """The array of column ``name``."""
        return self.data[name]

    def row(self, i: int) -> dict[str, Any]:
        """Row ``i`` as ``{column: value}`` (``int``, ``float``, ``bool``, ``str``; ``None``
        for a missing number)."""
        out: dict[str, Any] = {}
        for c in self.columns:
            v = self.data[c.name][i]
            if c.kind != "str" and np.isnan(v):
                v = None
            elif c.kind in ("int", "bool"):
                v = int(v) if c.kind == "int" else bool(v)
            elif c.kind == "float":
                v = float(v)
            out[c.name] = v
        return out

    @classmethod
    def from_values(cls, columns: Sequence[Column], values: Sequence[Sequence[Any]]) -> Table:
        """Build from one sequence of parsed values per column (``None`` for missing)."""
        data = {}
        for c, v in zip(columns, values, strict=True):
            if c.kind == "str":
                data[c.name] = np.array(["" if x is None else x for x in v], dtype=object)
            else:
                data[c.name] = np.array([np.nan if x is None else x for x in v], dtype=float)
        return cls(tuple(columns), data)


@dataclass(frozen=True)
class FolderState:
    """What :func:`inspect_folder` found: the folder and the cases already in it."""

    path: Path
    done: frozenset[int]
    resumed: bool
    files: tuple[str, ...] = ()
    status_counts: dict[str, int] = field(default_factory=dict)


# ---------------------------------------------------------------------------- folder
def inspect_folder(
    out: str | Path,
    fingerprint: str,
    columns: Sequence[Column],
    *,
    resume: bool,
    parameter: str = "--out",
) -> FolderState:
    """Check ``out`` before any work; write nothing.

    Parameters
    ----------
    out : str or Path
        The campaign's folder (it may not exist yet).
    fingerprint : str
        :attr:`~imdob.campaign.spec.Campaign.fingerprint` of the campaign to run.
    columns : sequence of Column
        The columns it writes.
    resume : bool
        Continue the campaign already in ``out``. Without an earlier campaign there the
        campaign simply starts.
    parameter : str
        Named in error messages.

    Raises
    ------
    InputError
        ``out`` is a file; it holds one of :data:`OWN_NAMES` that no campaign wrote; it holds
        another campaign's results; it holds this campaign's results and ``resume`` is false;
        the results file is damaged other than in its last line.
    """
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise InputError.rule(parameter, "be a directory, not a file", str(path))
    manifest = _read_manifest(path, parameter)
    if manifest is None:
        foreign = [n for n in OWN_NAMES if (path / n).exists()]
        if foreign:
            raise InputError.rule(
                parameter,
                f"not hold {foreign[0]!r} unless a campaign wrote it (imdob campaign writes only "
                "its own files; choose another folder)",
                str(path),
            )
        return FolderState(path, frozenset(), False)
    if manifest.get("fingerprint") != fingerprint:
        raise InputError.rule(
            parameter,
            f"hold no other campaign's results (it holds {manifest.get('name')!r}, "
            f"{manifest.get('cases')} cases, defined otherwise; choose another folder)",
            str(path),
        )
    if [list(c) for c in manifest.get("columns", [])] != [[c.name, c.kind] for c in columns]:
        raise InputError.rule(
            parameter,
            "hold results with this campaign's columns (written by another imdob)",
            str(path),
        )
    status = [c.name for c in columns].index("status")
    done: set[int] = set()
    counts: Counter[str] = Counter()
    for row in _rows(path / RESULTS, columns) if (path / RESULTS).exists() else ():
        done.add(row[0])
        counts[row[status]] += 1
    if not resume:
        raise InputError.rule(
            parameter,
            f"not hold this campaign already ({len(done)} of {manifest.get('cases')} cases "
            "done; pass --resume to continue it, or choose another folder)",
            str(path),
        )
    return FolderState(path, frozenset(done), True, tuple(manifest.get("files", ())), dict(counts))


def _read_manifest(path: Path, parameter: str) -> dict[str, Any] | None:
    file = path / MANIFEST
    if not file.exists():
        return None
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        data = None
    if not isinstance(data, dict) or data.get("kind") != _KIND:
        raise InputError.rule(
            parameter, f"hold a {MANIFEST} written by imdob campaign (this one is not)", str(path)
        )
    return data


def start_folder(
    state: FolderState, manifest: Mapping[str, Any], columns: Sequence[Column]
) -> Path:
    """Create the folder, the manifest and ``results.csv`` (or repair a torn last line).

    Returns
    -------
    Path
        The results file.
    """
    state.path.mkdir(parents=True, exist_ok=True)
    results = state.path / RESULTS
    header = _csv_line([c.name for c in columns])
    if state.resumed:
        if results.exists():
            _drop_torn_line(results)
        else:
            write_text_atomic(results, header)
        return results
    # a new campaign: a file of these names that appeared since inspect_folder is kept
    name = MANIFEST
    try:
        write_manifest(state.path, {**manifest, "files": [MANIFEST, RESULTS]}, new=True)
        name = RESULTS
        try:
            write_text_atomic(results, header, may_replace=lambda _p: False)
        except BaseException:
            (state.path / MANIFEST).unlink(missing_ok=True)
            raise
    except FileExistsError:
        raise InputError.rule(
            "--out",
            f"not hold {name!r} unless a campaign wrote it (it appeared after the folder was "
            "checked; it was left alone)",
            str(state.path),
        ) from None
    return results


def _drop_torn_line(path: Path) -> None:
    """Cut a last line that has no newline (a row whose write was interrupted)."""
    with open(path, "rb+") as stream:
        end = stream.seek(0, os.SEEK_END)
        position = end
        while position > 0:
            step = min(1 << 16, position)
            stream.seek(position - step)
            chunk = stream.read(step)
            if position == end and chunk.endswith(b"\n"):
                return
            newline = chunk.rfind(b"\n")
            if newline >= 0:
                stream.truncate(position - step + newline + 1)
                return
            position -= step


def write_manifest(path: Path, manifest: Mapping[str, Any], *, new: bool = False) -> None:
    """Write ``campaign.json`` (atomically) with the kind and the imdob version added;
    ``new``: only if no file of that name exists at the moment of writing
    (:class:`FileExistsError`)."""
    data = {"kind": _KIND, "imdob": __version__, **manifest}
    write_text_atomic(
        path / MANIFEST,
        json.dumps(data, indent=1, allow_nan=False) + "\n",
        may_replace=(lambda _p: False) if new else None,
    )


@contextmanager
def locked_folder(path: Path) -> Iterator[bool]:
    """Hold an exclusive lock on the campaign folder ``path`` (``flock`` on the folder itself,
    released when the process ends, however it ends): two campaigns in one folder would both
    run every case. The folder is created if needed; yields whether it was.

    Raises
    ------
    InputError
        Another process holds the lock (another campaign is running in ``path``).
    """
    created = not path.exists()
    path.mkdir(parents=True, exist_ok=True)
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows: no lock
        yield created
        return
    fd = os.open(path, os.O_RDONLY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise InputError.rule(
                "--out",
                "not be in use by another imdob campaign (one is running in it now; wait for "
                "it, or choose another folder)",
                str(path),
            ) from None
        yield created
    finally:
        os.close(fd)


def update_manifest(path: Path, **changes: Any) -> None:
    """Change some entries of the manifest."""
    current = _read_manifest(path, "--out") or {}
    write_manifest(path, {**current, **changes})


# ---------------------------------------------------------------------------- rows
def append_rows(path: Path, columns: Sequence[Column], rows: Iterable[Mapping[str, Any]]) -> None:
    """Append rows to the results file in one write, flushed and synced to disk."""
    text = "".join(_csv_line([c.format(r.get(c.name)) for c in columns]) for r in rows)
    with open(path, "a", encoding="utf-8", newline="") as stream:
        stream.write(text)
        stream.flush()
        os.fsync(stream.fileno())


def read_rows(path: Path, columns: Sequence[Column]) -> list[dict[str, Any]]:
    """The complete rows of the results file, once per case (a torn last line is left out).

    Raises
    ------
    InputError
        A header other than ``columns`` or a damaged row before the last line.
    """
    names = [c.name for c in columns]
    return [dict(zip(names, values, strict=True)) for values in _rows(path, columns)]


def load_table(path: Path, columns: Sequence[Column]) -> Table:
    """The results file as a :class:`Table` (read row by row: no dictionary per row)."""
    values: list[list[Any]] = [[] for _ in columns]
    for row in _rows(path, columns):
        for column, value in zip(values, row, strict=True):
            column.append(value)
    return Table.from_values(columns, values)


def _rows(path: Path, columns: Sequence[Column]) -> Iterator[list[Any]]:
    """The parsed values of each complete row, first occurrence of each case, in file order."""
    with open(path, encoding="utf-8", newline="") as stream:
        header = stream.readline()
        if next(csv.reader([header]), None) != [c.name for c in columns]:
            raise InputError.rule(
                "--out", f"hold a {RESULTS} with this campaign's columns", str(path.parent)
            )
        seen: set[int] = set()
        for number, line in enumerate(stream, start=2):
            if not line.endswith("\n"):
                return  # a last line without its newline is torn
            try:
                cells = next(csv.reader([line]))
                if len(cells) != len(columns):
                    raise ValueError(cells)
                values = [c.parse(cell) for c, cell in zip(columns, cells, strict=True)]
            except ValueError:
                raise InputError(
                    f"--out must hold an undamaged {RESULTS}, got {str(path)!r}: line {number} "
                    "is not a row of this campaign"
                ) from None
            if values[0] not in seen:
                seen.add(values[0])
                yield values


def sort_results(path: Path, columns: Sequence[Column]) -> None:
    """Rewrite the results file (which holds only complete rows) in case order, once per case,
    every line as it was."""
    with open(path, encoding="utf-8", newline="") as stream:
        header = stream.readline()
        lines: dict[int, str] = {}
        for line in stream:
            lines.setdefault(int(line.split(",", 1)[0]), line)  # ``case`` comes first
    write_text_atomic(path, header + "".join(lines[k] for k in sorted(lines)))


def _csv_line(cells: Sequence[str]) -> str:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(cells)
    return buffer.getvalue()
