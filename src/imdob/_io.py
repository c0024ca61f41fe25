"""Atomic file writes: a temporary file in the target's folder, flushed, then renamed.

A reader never sees a half-written file, and an interrupted write leaves the old file (or
nothing) in place, never a partial one. With ``may_replace`` a write never replaces a file it
may not: a new file is linked into place only if the name is still free (``os.link`` fails on
an existing name), and an existing one is moved aside and checked there, at the moment of
replacing, not only when the command started.

Also here: :func:`signals_held` (SIGINT and SIGTERM wait until a block is done) and
:func:`sigterm_raises` (SIGTERM raises :class:`Terminated` in a block, so the clean-up of an
interrupted write runs for both signals).
"""

from __future__ import annotations

import errno
import os
import secrets
import signal
import tempfile
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived inside :func:`sigterm_raises` (what was being written has been removed).

    Parameters
    ----------
    signum : int
        The signal (``signal.SIGTERM``).
    """

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(f"signal {signum}: the output was not written")


def write_atomic(
    path: str | Path,
    write: Callable[[IO[Any]], object],
    *,
    binary: bool,
    may_replace: Callable[[Path], bool] | None = None,
) -> Path:
    """Call ``write(stream)`` on a temporary file beside ``path``, then rename it to ``path``.

    Parameters
    ----------
    path : str or Path
        The file to create or replace. Its folder must exist.
    write : callable
        Writes the content to the open stream it is given.
    binary : bool
        Open the stream in binary mode (else text, UTF-8, newlines as written).
    may_replace : callable, optional
        Given: ``path`` is created only if it is still absent at that moment (a hard link,
        which fails on an existing name), and an existing file is replaced only if
        ``may_replace(file)`` is true, asked about it once it has been moved aside (so it
        cannot change between the check and the replacement); otherwise the file is put
        back, :class:`FileExistsError` is raised and nothing of the user's is lost.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    FileNotFoundError
        If the folder of ``path`` does not exist.
    FileExistsError
        ``may_replace`` was given and ``path`` exists and may not be replaced.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise FileNotFoundError(f"directory {str(path.parent)!r} does not exist")
    handle, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        mode = "wb" if binary else "w"
        encoding = None if binary else "utf-8"
        newline = None if binary else ""
        with os.fdopen(handle, mode, encoding=encoding, newline=newline) as stream:
            write(stream)
            stream.flush()
            os.fsync(stream.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        if may_replace is None or not _link_new(tmp, path, may_replace):
            os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _link_new(tmp: str, path: Path, may_replace: Callable[[Path], bool]) -> bool:
    """Put ``tmp`` at ``path`` without ever replacing a file ``may_replace`` refuses.

    A free name gets a hard link (which fails if the name is taken meanwhile). A taken one is
    first moved aside (a rename: nothing can change it through ``path`` any more) and
    ``may_replace`` is asked about the file moved aside; if it refuses, the file goes back,
    and if a new file appears at ``path`` meanwhile, that one is kept. True: done (``tmp``
    removed); False: no hard links on this file system, the caller renames after the check.
    """
    refused = FileExistsError(errno.EEXIST, "exists and is not imdob's to replace", str(path))
    while True:
        try:
            os.link(tmp, path)
            Path(tmp).unlink()
            return True
        except FileExistsError:
            pass
        except OSError:  # a file system without hard links: check, then rename
            if path.exists() and not may_replace(path):
                raise refused from None
            return False
        if path.is_dir():
            raise refused
        aside = path.parent / f".{path.name}.{secrets.token_hex(4)}.aside"
        try:
            os.rename(path, aside)
        except FileNotFoundError:
            continue  # removed meanwhile: the name is free again
        if not may_replace(aside):
            _put_back(aside, path)
            raise refused
        try:
            os.link(tmp, path)
        except FileExistsError:  # a file appeared at ``path`` meanwhile: it is kept
            aside.unlink()
            raise refused from None
        aside.unlink()
        Path(tmp).unlink()
        return True


def _put_back(aside: Path, path: Path) -> None:
    """Return a file moved aside to ``path``; if ``path`` was taken meanwhile, both are kept
    (the error names where the first one is)."""
    try:
        os.link(aside, path)
    except FileExistsError:
        raise FileExistsError(
            errno.EEXIST, f"exists; the file that was there first is now {aside.name}", str(path)
        ) from None
    aside.unlink()


def write_text_atomic(
    path: str | Path, text: str, *, may_replace: Callable[[Path], bool] | None = None
) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; see :func:`write_atomic`."""
    return write_atomic(
        path, lambda stream: stream.write(text), binary=False, may_replace=may_replace
    )


def write_npz_atomic(
    path: str | Path, arrays: dict[str, Any], *, may_replace: Callable[[Path], bool] | None = None
) -> Path:
    """``numpy.savez`` of ``arrays`` to ``path`` atomically; see :func:`write_atomic`."""
    import numpy as np

    return write_atomic(
        path, lambda stream: np.savez(stream, **arrays), binary=True, may_replace=may_replace
    )


@contextmanager
def sigterm_raises() -> Iterator[None]:
    """Within the block SIGTERM raises :class:`Terminated` (main thread only; restored after)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def terminate(signum: int, frame: object) -> None:
        raise Terminated(signum)

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextmanager
def signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM wait until the block is done (they are delivered after it; POSIX)."""
    if not hasattr(signal, "pthread_sigmask"):  # pragma: no cover - Windows
        yield
        return
    held = {signal.SIGINT, signal.SIGTERM}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _umask() -> int:
    """The process umask (read by setting and restoring it: POSIX has no getter)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


class _Deferred:
    """Signals recorded by :func:`signals_deferred`, raised by :meth:`check`."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def check(self) -> None:
        """Raise what a recorded signal would have raised (once)."""
        signum, self.signum = self.signum, None
        if signum == signal.SIGTERM:
            raise Terminated(signum)
        if signum is not None:
            raise KeyboardInterrupt


@contextmanager
def signals_deferred() -> Iterator[_Deferred]:
    """SIGINT and SIGTERM are recorded, not acted on, inside the block; ``check()`` raises
    for a recorded one (:class:`KeyboardInterrupt`, :class:`Terminated`), and so does the end
    of the block. Unlike :func:`signals_held` this holds whichever thread the signal reaches
    (Python runs its handlers in the main thread); main thread only, else a no-op."""
    deferred = _Deferred()
    if threading.current_thread() is not threading.main_thread():
        yield deferred
        return

    def record(signum: int, frame: object) -> None:
        deferred.signum = signum

    previous = {n: signal.signal(n, record) for n in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield deferred
    finally:
        for n, handler in previous.items():
            signal.signal(n, handler)
    deferred.check()
