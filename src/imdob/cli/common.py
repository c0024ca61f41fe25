"""Helpers shared by the subcommand modules: output container, list parsing, output folders."""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from imdob._io import signals_deferred, signals_held, write_atomic, write_text_atomic
from imdob._json import to_jsonable
from imdob.errors import InputError
from imdob.observer.filter import MAX_DEFAULT_NU, DisturbanceModel, validate_sigma
from imdob.scenario.expressions import parse_expression

if TYPE_CHECKING:
    import argparse

    from imdob.scenario.model import Scenario

__all__ = [
    "CommandOutput",
    "apply_design_options",
    "claim_outputs",
    "load_scenario_from_args",
    "output_folder",
    "parse_complex_list",
    "parse_list",
    "record_outputs",
    "to_jsonable",
    "write_outputs",
]


@dataclass(frozen=True)
class CommandOutput:
    """What a subcommand produced: ``data`` for ``--json``, ``text`` for people."""

    data: dict[str, Any]
    text: str = ""
    files: tuple[str, ...] = field(default=())


def load_scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The scenario of ``--scenario FILE`` or ``--robot NAME`` (not both), else the paper's."""
    from imdob.scenario.model import load_scenario, robot_scenario

    robot = getattr(args, "robot", None)
    if robot is None:
        return load_scenario(args.scenario)
    if args.scenario is not None:
        raise InputError.rule(
            "--robot", "not be given with --scenario (set [plant] robot in the file)", robot
        )
    return robot_scenario(robot, "--robot")


def parse_list(name: str, text: str) -> list[float]:
    """Parse ``"0,2,3,5"`` or ``"pi/5, 1e-3"`` into floats; the error names ``name``."""
    items = [item.strip() for item in text.split(",")]
    if not text.strip() or any(not item for item in items):
        raise InputError.rule(name, "be a comma-separated list of numbers", text)
    return [parse_expression(name, item) for item in items]


def parse_complex_list(name: str, text: str) -> list[complex]:
    """Parse ``"-1,-2+1j,-2-1j"`` into complex numbers (``j`` for the imaginary unit)."""
    items = [item.strip().replace(" ", "") for item in text.split(",")]
    if not text.strip() or any(not item for item in items):
        raise InputError.rule(name, "be a comma-separated list of numbers", text)
    values: list[complex] = []
    for item in items:
        try:  # complex() would also read "-٣" as -3 and "1_0" as 10: the forms refused
            if not item.isascii() or "_" in item:
                raise ValueError(item)
            value = complex(item)
        except ValueError:
            value = complex(parse_expression(name, item))
        if not (math.isfinite(value.real) and math.isfinite(value.imag)):
            raise InputError.rule(name, "contain only finite numbers", item)
        values.append(value)
    return values


def apply_design_options(scenario: Scenario, args: argparse.Namespace) -> Scenario:
    """The scenario with ``--sigma``, ``--frequencies`` and ``--alpha-poles`` applied.

    Options a command does not define are skipped. A new frequency set without
    ``--alpha-poles`` puts every root of ``p_alpha`` at -1 (the default), for its ``nu``;
    ``--sigma`` is checked against that ``nu``
    (:func:`~imdob.observer.filter.validate_sigma`).
    """
    changes: dict[str, Any] = {}
    frequencies = scenario.internal_model_observer().internal_model.disturbance.frequencies
    if getattr(args, "frequencies", None) is not None:
        frequencies = tuple(parse_list("--frequencies", args.frequencies))
        changes["frequencies"] = frequencies
        nu = DisturbanceModel(frequencies).nu
        if getattr(args, "alpha_poles", None) is None and nu > MAX_DEFAULT_NU:
            raise InputError(
                f"--frequencies must give a model order nu <= {MAX_DEFAULT_NU} with the default "
                f"alpha (p_alpha = (s + 1)^nu is not Hurwitz in double precision beyond), got "
                f"{len(frequencies)} frequencies (nu = {nu})"
            )
        changes["alpha_poles"] = (-1.0 + 0j,) * nu
    if getattr(args, "alpha_poles", None) is not None:
        changes["alpha_poles"] = tuple(parse_complex_list("--alpha-poles", args.alpha_poles))
    if getattr(args, "sigma", None) is not None:
        value = parse_expression("--sigma", args.sigma)
        changes["sigma"] = validate_sigma(value, DisturbanceModel(frequencies).nu, "--sigma")
    return scenario.replace_observer("proposed", **changes) if changes else scenario


def output_folder(name: str, text: str | None, contents: Sequence[str] = ()) -> Path | None:
    """The directory option ``name`` (``--out``) as a path, checked before any work is done.

    Parameters
    ----------
    name : str
        The option, for the error message.
    text : str or None
        Its value; ``None`` (not given) gives ``None``.
    contents : sequence of str
        Names the command will write in the directory: none of them may be a directory already.

    Returns
    -------
    pathlib.Path or None
        The directory (it may not exist yet), or ``None`` when not given.

    Raises
    ------
    InputError
        An empty value, an existing file, a path through a file, or a directory holding a
        directory where a file is to be written.
    """
    if text is None:
        return None
    if not text.strip():
        raise InputError.rule(name, "be a directory path", text)
    path = Path(text)
    try:
        existing = next(p for p in (path, *path.parents) if p.exists())
        blocked = [item for item in contents if (path / item).is_dir()]
    except OSError as exc:
        raise InputError(
            f"{name} must be a usable directory path, got {text!r}: {exc.strerror}"
        ) from None
    if not existing.is_dir():
        rule = (
            "be a directory, not a file"
            if existing == path
            else f"be a path of directories ({str(existing)!r} is a file)"
        )
        raise InputError.rule(name, rule, text)
    if blocked:
        raise InputError.rule(name, f"not hold a directory named {blocked[0]!r}", text)
    claim_outputs(name, path, contents)
    return path


#: In an ``--out`` folder of ``simulate`` or ``loop``: the files imdob wrote there, one a line.
OUTPUTS_MANIFEST = ".imdob-outputs"


def claim_outputs(name: str, folder: Path, files: Sequence[str]) -> None:
    """Refuse to write over a file imdob did not write: each of ``files`` (relative to
    ``folder``) must be absent or listed in the folder's :data:`OUTPUTS_MANIFEST`.

    Parameters
    ----------
    name : str
        The option, for the error message.
    folder : Path
        The output folder.
    files : sequence of str
        The files the command is about to write.

    Raises
    ------
    InputError
        A file of that name exists and imdob did not write it, or a directory stands there.
    """
    owned = _owned(folder)
    for rel in files:
        target = folder / rel
        if target.is_dir():
            raise InputError.rule(name, f"not hold a directory named {rel!r}", str(folder))
        if target.exists() and rel not in owned:
            raise InputError(
                f"{name} must not hold files imdob did not write, got {str(folder)!r} with "
                f"{rel!r} (move it or choose another folder)"
            )


def record_outputs(folder: Path, files: Sequence[str]) -> None:
    """Add ``files`` (relative to ``folder``) to the folder's :data:`OUTPUTS_MANIFEST`.

    Parameters
    ----------
    folder : Path
        The output folder.
    files : sequence of str
        The files the command wrote.
    """
    names = sorted(_owned(folder) | set(files))
    write_text_atomic(folder / OUTPUTS_MANIFEST, "".join(f"{n}\n" for n in names))


def _owned(folder: Path) -> set[str]:
    try:
        text = (folder / OUTPUTS_MANIFEST).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return set()
    return {line for line in text.splitlines() if line}


#: What :func:`write_outputs` writes: a relative name and (writer of the stream, binary).
Outputs = Mapping[str, tuple[Callable[[IO[Any]], None], bool]]


def write_outputs(name: str, folder: Path, outputs: Outputs) -> list[str]:
    """Write ``outputs`` into ``folder`` (the ``--out`` of ``simulate`` and ``loop``).

    The folder's files are checked again at this moment (:func:`claim_outputs`), the names
    are recorded in :data:`OUTPUTS_MANIFEST` first and then each file is written atomically;
    a new name is created only if it is still free when its file is put in place (a file a
    user put there meanwhile is kept, and the command refuses). If anything fails or SIGINT or
    SIGTERM arrives, the new files, the new manifest entries and the folders this call made
    are removed again, so the folder is as it was (files imdob had written there before and
    has replaced stay replaced).

    Parameters
    ----------
    name : str
        The option, for the error message.
    folder : Path
        The output folder (it may not exist yet).
    outputs : mapping
        Relative name -> (function writing the content to a stream, binary stream or not).

    Returns
    -------
    list of str
        The paths written.

    Raises
    ------
    InputError
        A name is taken by a file imdob did not write (also one that appeared while the
        command ran), or the folder is not writable.
    """
    names = list(outputs)
    claim_outputs(name, folder, names)
    owned = _owned(folder)
    had_manifest = (folder / OUTPUTS_MANIFEST).exists()
    created: list[Path] = []
    written: list[str] = []
    try:
        with signals_deferred() as signals:  # acted on between files, so ``written`` is exact
            for rel in names:
                _make_folders((folder / rel).parent, created)
            record_outputs(folder, names)  # first: a file on disk is always listed
            for rel, (write, binary) in outputs.items():
                signals.check()
                mine = rel in owned
                write_atomic(folder / rel, write, binary=binary, may_replace=lambda _p, m=mine: m)
                written.append(rel)
    except BaseException as exc:
        with signals_held():
            _undo_outputs(folder, owned, had_manifest, written, created)
        if isinstance(exc, FileExistsError):
            rel = names[len(written)]
            raise InputError(
                f"{name} must not hold files imdob did not write, got {str(folder)!r} with "
                f"{rel!r}, which appeared while the command ran (it was left alone and nothing "
                "was written; move it or choose another folder)"
            ) from None
        if isinstance(exc, OSError):
            raise InputError.rule(
                name, "be a writable folder", f"{folder} ({exc.strerror})"
            ) from None
        raise
    return [str(folder / rel) for rel in names]


def _make_folders(path: Path, created: list[Path]) -> None:
    """``mkdir -p path``, appending each folder made to ``created`` (outermost first)."""
    missing = [p for p in (path, *path.parents) if not p.exists()]
    for folder in reversed(missing):
        try:
            folder.mkdir()
        except FileExistsError:
            continue
        created.append(folder)


def _undo_outputs(
    folder: Path, owned: set[str], had_manifest: bool, written: list[str], created: list[Path]
) -> None:
    """Put ``folder`` back as :func:`write_outputs` found it (best effort, never raises)."""
    try:
        for rel in written:
            if rel not in owned:
                (folder / rel).unlink(missing_ok=True)
        kept = sorted(owned)
        if kept or had_manifest:
            write_text_atomic(folder / OUTPUTS_MANIFEST, "".join(f"{n}\n" for n in kept))
        else:
            (folder / OUTPUTS_MANIFEST).unlink(missing_ok=True)
    except OSError:
        pass
    for path in reversed(created):
        with contextlib.suppress(OSError):
            path.rmdir()  # only if empty: a user's file keeps its folder
