"""Running a campaign on Dask: a local cluster or any scheduler, batches, rows as they finish.

:func:`connect` gives a :class:`Cluster`: by default a :class:`distributed.LocalCluster` of
worker *processes* (one thread each, so every case has a core and the GIL is no limit), with
its dashboard on a free local port (:attr:`Cluster.dashboard`; bokeh comes with the
``campaign`` extra), or a client of a running scheduler (``--scheduler tcp://host:8786``, or
the scheduler file that ``dask-scheduler --scheduler-file`` and dask-jobqueue write). A
scheduler that does not answer within :data:`CONNECT_TIMEOUT` is bad input. A Python user
with a :class:`distributed.Client` of their own hands it to :func:`run_campaign` as
``client=`` instead.

:func:`run_campaign` submits the cases not yet in the results file as tasks of a few cases
each: the first tasks hold one case, later ones as many as take about ``task_seconds`` at the
mean case time seen so far, fewer towards the end so that no worker is left with a long tail.
Twice as many tasks as workers are in flight, so a worker never waits for the next one. Rows
are appended to ``results.csv`` as each task finishes (:mod:`imdob.campaign.store`); a task
whose worker dies is run again by Dask, and one that kills its workers
(:class:`distributed.KilledWorker`) is split into single cases, whose rows say ``lost``.
Ctrl-C (or SIGTERM, as batch systems send) stops the run when the next task has finished and
its rows are written (a second Ctrl-C at once), cancels what is in flight and leaves the
results file complete up to the last finished task, for ``--resume``.

The module imports without Dask (the ``campaign`` extra): :func:`require_dask` says what to
install. Worker processes are spawned, so a script that starts a local cluster runs its own
work under ``if __name__ == "__main__":`` (the command line does).
"""

from __future__ import annotations

import json
import logging
import math
import os
import signal
import threading
import time
from collections import Counter, deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from imdob._display import Display, Displayed
from imdob.campaign import runner
from imdob.campaign.spec import Campaign
from imdob.campaign.store import (
    FolderState,
    append_rows,
    sort_results,
    start_folder,
    update_manifest,
)
from imdob.errors import InputError

try:
    import distributed
except ImportError:  # the optional extra ``campaign`` is not installed
    # mypy types the name as the module; None is how this module knows the extra is absent
    distributed = None  # type: ignore[assignment]

#: Seconds to wait for a scheduler to answer.
CONNECT_TIMEOUT = 5.0
#: Seconds to wait for a scheduler's first worker.
WORKER_TIMEOUT = 30.0
#: Target run time of one task [s] (scheduling costs a few ms per task).
TASK_SECONDS = 1.0
#: Tasks in flight per worker.
_IN_FLIGHT = 2
#: ``--workers`` may ask for at most this many local worker processes per core.
MAX_WORKERS_PER_CORE = 4
#: Where a local cluster serves its dashboard: this machine only, a free port.
_LOCAL_DASHBOARD = "127.0.0.1:0"

ProgressCallback = Callable[["Progress"], None]


def require_dask() -> None:
    """Raise :class:`~imdob.errors.InputError` (one line, what to install) without Dask."""
    if distributed is None:
        raise InputError(
            "imdob campaign needs dask.distributed, which is not installed: "
            "pip install 'imdob[campaign]'"
        )


# ---------------------------------------------------------------------------- cluster
@dataclass(frozen=True)
class Cluster:
    """A Dask client, where its workers are (``description``) and, for a local cluster, the
    address of its dashboard (``None`` otherwise)."""

    client: Any
    description: str
    dashboard: str | None = None

    @property
    def workers(self) -> int:
        """Worker threads now connected (at least 1)."""
        return max(1, sum(self.client.nthreads().values()))

    def worker_pids(self) -> dict[str, int]:
        """``{worker address: process id}``; imports the analyses on every worker."""
        return self.client.run(runner.ready)


@contextmanager
def connect(
    *,
    scheduler: str | None = None,
    scheduler_file: str | Path | None = None,
    workers: int | None = None,
    timeout: float = CONNECT_TIMEOUT,
) -> Iterator[Cluster]:
    """Connect to a scheduler, or start a local cluster of ``workers`` processes.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``).
    scheduler_file : str or Path, optional
        A scheduler file (JSON with its ``address``).
    workers : int, optional
        Worker processes of the local cluster (default: one per core).
    timeout : float
        Seconds to wait for a scheduler to answer.

    Yields
    ------
    Cluster
        Closed (and a local cluster shut down) on exit.

    Raises
    ------
    InputError
        More than one of the three given, a bad worker count, a missing or unreadable
        scheduler file, a scheduler that does not answer or has no worker.
    """
    require_dask()
    given = [
        n
        for n, v in (
            ("--scheduler", scheduler),
            ("--scheduler-file", scheduler_file),
            ("--workers", workers),
        )
        if v is not None
    ]
    if len(given) > 1:
        raise InputError(f"{given[0]} and {given[1]} exclude each other: give one of them")
    check_workers(workers)
    local = None
    if scheduler_file is not None:
        client = _client(
            "--scheduler-file", _scheduler_address(scheduler_file), timeout, scheduler_file
        )
        description = f"scheduler {client.scheduler.address} (from {scheduler_file})"
    elif scheduler is not None:
        client = _client("--scheduler", scheduler, timeout, scheduler)
        description = f"scheduler {client.scheduler.address}"
    else:
        n = workers or os.cpu_count() or 1
        with _sigint_ignored():  # inherited: Ctrl-C in a terminal reaches this process only
            local = distributed.LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                dashboard_address=_LOCAL_DASHBOARD,
                # a case's failure is the campaign's row (status error, its message); the
                # workers' own ERROR logs are a shutdown race (a heartbeat to a scheduler
                # that has closed, with a traceback) seen on Ctrl-C under load
                silence_logs=logging.CRITICAL,
            )
        client = distributed.Client(local, set_as_default=False)
        description = f"local cluster, {n} worker process{'es' if n > 1 else ''}"
    try:
        if local is None:
            _wait_for_workers(client, given[0], scheduler or str(scheduler_file))
            yield Cluster(client, description)
        else:
            yield Cluster(client, description, local.dashboard_link)
    finally:
        client.close()
        if local is not None:
            local.close()


def check_workers(workers: int | None) -> None:
    """Refuse a local worker count that is not a positive integer or exceeds
    :data:`MAX_WORKERS_PER_CORE` per core (each worker is a process of about 200 MB)."""
    if workers is None:
        return
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError.rule("--workers", "be a positive integer", workers)
    cores = os.cpu_count() or 1
    if workers > MAX_WORKERS_PER_CORE * cores:
        raise InputError.rule(
            "--workers",
            f"be at most {MAX_WORKERS_PER_CORE} x the {cores} cores = "
            f"{MAX_WORKERS_PER_CORE * cores} (one worker process per case at a time)",
            workers,
        )


def _wait_for_workers(client: Any, parameter: str, given: object) -> None:
    """Wait up to :data:`WORKER_TIMEOUT` for a first worker; none is bad input."""
    try:
        client.wait_for_workers(1, timeout=WORKER_TIMEOUT)
    except TimeoutError:
        raise InputError.rule(
            parameter,
            f"name a scheduler with workers (none joined in {WORKER_TIMEOUT:g} s)",
            given,
        ) from None


def _client(parameter: str, address: str, timeout: float, given: object) -> Any:
    from distributed.comm.addressing import get_address_host_port, parse_address

    try:  # checked before a Client exists: a failed Client's __del__ prints a traceback
        if parse_address(address, strict=False)[0] in ("tcp", "tls"):
            get_address_host_port(address)
    except (ValueError, TypeError) as exc:
        raise InputError.rule(
            parameter, f"be a scheduler address such as tcp://host:8786 ({exc})", given
        ) from None
    try:
        return distributed.Client(address, timeout=f"{timeout}s", set_as_default=False)
    except (OSError, TimeoutError) as exc:
        shown = "" if address == given else f" ({address})"
        raise InputError(
            f"{parameter} must name a running Dask scheduler, got {str(given)!r}{shown}: no "
            f"answer within {timeout:g} s ({type(exc).__name__})"
        ) from None
    except (ValueError, TypeError) as exc:
        raise InputError.rule(
            parameter, f"be a scheduler address such as tcp://host:8786 ({exc})", given
        ) from None


def _scheduler_address(path: str | Path) -> str:
    file = Path(path)
    try:
        address = json.loads(file.read_text(encoding="utf-8")).get("address")
    except FileNotFoundError:
        raise InputError.rule("--scheduler-file", "be an existing file", str(path)) from None
    except (OSError, UnicodeDecodeError, ValueError, AttributeError):
        address = None
    if not isinstance(address, str):
        raise InputError.rule(
            "--scheduler-file", "be a Dask scheduler file (JSON with an address)", str(path)
        )
    return address


# ---------------------------------------------------------------------------- progress
@dataclass(frozen=True)
class Progress:
    """Where a campaign is: counts, rate and the estimated time left."""

    done: int
    total: int
    not_ok: int
    elapsed: float
    ran: int

    @property
    def rate(self) -> float | None:
        """Cases per second in this run."""
        return self.ran / self.elapsed if self.ran and self.elapsed > 0 else None

    @property
    def eta(self) -> float | None:
        """Seconds left at :attr:`rate`."""
        rate = self.rate
        return (self.total - self.done) / rate if rate else None

    def line(self) -> str:
        """``120/600 cases (3 not ok), 9.8 cases/s, 12 s elapsed, ETA 49 s``."""
        rate, eta = self.rate, self.eta
        parts = [f"{self.done}/{self.total} cases ({self.not_ok} not ok)"]
        if rate is not None:
            parts.append(f"{rate:.3g} cases/s")
        parts.append(f"{_duration(self.elapsed)} elapsed")
        if eta is not None and self.done < self.total:
            parts.append(f"ETA {_duration(eta)}")
        return ", ".join(parts)


def _duration(seconds: float) -> str:
    if seconds < 100:
        return f"{seconds:.0f} s"
    minutes, s = divmod(round(seconds), 60)
    return (
        f"{minutes // 60} h {minutes % 60:02d} min" if minutes >= 60 else f"{minutes} min {s:02d} s"
    )


# ---------------------------------------------------------------------------- running
@dataclass(frozen=True, repr=False)
class ExecutionResult(Displayed):
    """What :func:`run_campaign` did.

    ``seconds`` runs from the first task submitted to the last row written; ``case_seconds``
    adds up the wall time of the cases run, so ``efficiency = case_seconds / (seconds *
    workers)`` is the share of the workers' time spent in cases.
    """

    out_dir: Path
    total: int
    done: int
    ran: int
    status_counts: dict[str, int] = field(default_factory=dict)
    seconds: float = 0.0
    case_seconds: float = 0.0
    workers: int = 1
    tasks: int = 0
    cluster: str = ""

    @property
    def complete(self) -> bool:
        """Every case is in the results table."""
        return self.done == self.total

    @property
    def efficiency(self) -> float | None:
        """Share of the workers' time spent running cases (``None`` if none ran)."""
        busy = self.seconds * self.workers
        return self.case_seconds / busy if self.ran and busy > 0 else None

    def _display(self) -> Display:
        done = f"{self.done} of {self.total} cases" + ("" if self.complete else " (incomplete)")
        return f"campaign run into {self.out_dir}", [
            ("done", done),
            ("status", self.status_counts),
            ("ran now", self.ran),
            ("seconds", self.seconds),
            ("workers, efficiency", (self.workers, self.efficiency)),
            ("cluster", self.cluster),
        ]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "out_dir": str(self.out_dir),
            "cases": self.total,
            "done": self.done,
            "ran": self.ran,
            "complete": self.complete,
            "status_counts": dict(self.status_counts),
            "seconds": self.seconds,
            "case_seconds": self.case_seconds,
            "efficiency": self.efficiency,
            "workers": self.workers,
            "tasks": self.tasks,
            "cluster": self.cluster,
        }


def run_campaign(
    campaign: Campaign,
    state: FolderState,
    cluster: Cluster | None = None,
    *,
    client: Any = None,
    task_seconds: float = TASK_SECONDS,
    progress: ProgressCallback | None = None,
) -> ExecutionResult:
    """Run the cases of ``campaign`` not yet in ``state``'s folder; append their rows.

    Parameters
    ----------
    campaign : Campaign
        The campaign.
    state : FolderState
        From :func:`~imdob.campaign.store.inspect_folder` (which cases are done).
    cluster : Cluster or None
        From :func:`connect`; ``None`` will do when every case is done or ``client`` is given.
    client : distributed.Client, optional
        A client of the user's own (of a :class:`distributed.LocalCluster`, dask-jobqueue, a
        scheduler by address), used instead of ``cluster``; it stays open. Its workers must
        be able to import imdob.
    task_seconds : float
        Target run time of one task.
    progress : callable, optional
        Called with a :class:`Progress` after each finished task.

    Returns
    -------
    ExecutionResult

    Raises
    ------
    InputError
        Both ``cluster`` and ``client`` given, ``client`` not a :class:`distributed.Client`,
        or no worker joined it within :data:`WORKER_TIMEOUT`; neither given while cases are
        left to run.

    Examples
    --------
    With a cluster of one's own (under ``if __name__ == "__main__":`` in a script)::

        from distributed import Client, LocalCluster
        from imdob.campaign import execute, runner, store
        from imdob.campaign.spec import load_campaign

        campaign = load_campaign("campaign.toml")
        state = store.inspect_folder(
            "out", campaign.fingerprint, runner.columns(campaign), resume=False
        )
        with LocalCluster(n_workers=2, threads_per_worker=1) as local, Client(local) as client:
            result = execute.run_campaign(campaign, state, client=client)
    """
    if client is not None:
        cluster = _user_cluster(cluster, client)
    columns = runner.columns(campaign)
    manifest = {
        "name": campaign.name,
        "fingerprint": campaign.fingerprint,
        "cases": campaign.cases,
        "columns": [[c.name, c.kind] for c in columns],
        "campaign_file": campaign.source,
        "campaign_text": campaign.text,
    }
    results = start_folder(state, manifest, columns)
    todo = deque(i for i in range(campaign.cases) if i not in state.done)
    counts: Counter[str] = Counter(state.status_counts)
    if not todo:
        sort_results(results, columns)
        update_manifest(state.path, done=campaign.cases, complete=True)
        return ExecutionResult(
            state.path,
            campaign.cases,
            campaign.cases,
            0,
            dict(counts),
            cluster="none (every case was done)",
        )
    if cluster is None:
        raise InputError.rule("cluster or client", "be given while cases are left to run", None)
    try:
        cluster.worker_pids()  # imports on every worker before the first case is timed
    except Exception as exc:
        raise RuntimeError(
            f"the workers of {cluster.description} cannot run imdob's cases (is imdob "
            f"installed where they run?): {type(exc).__name__}: {exc}"
        ) from exc
    client = cluster.client
    batches = _Batches(todo, cluster.workers, task_seconds)
    in_flight: dict[Any, list[int]] = {}
    finished = distributed.as_completed(loop=client.loop)

    def submit(batch: list[int]) -> None:
        future = client.submit(runner.run_batch, campaign, batch, pure=False)
        in_flight[future] = batch
        finished.add(future)
        batches.tasks += 1

    def top_up() -> None:
        while batches.todo and len(in_flight) < _IN_FLIGHT * batches.workers:
            submit(batches.next())

    done, start = len(state.done), time.perf_counter()
    with _stop_signals() as stop:
        try:
            top_up()
            for future in finished:
                rows = task_rows(campaign, future, in_flight.pop(future), submit)
                del future  # let the cluster forget the result
                if rows:
                    append_rows(results, columns, rows)
                    done += len(rows)
                    counts.update(r["status"] for r in rows)
                    batches.record(rows)
                if progress is not None:
                    elapsed = time.perf_counter() - start
                    ran = batches.cases
                    progress(Progress(done, campaign.cases, done - counts["ok"], elapsed, ran))
                if stop.asked:
                    raise KeyboardInterrupt
                top_up()
        except BaseException:
            with suppress(Exception):  # the cluster may be gone already
                client.cancel(list(in_flight))
            raise
    seconds = time.perf_counter() - start
    if done == campaign.cases:
        sort_results(results, columns)
    update_manifest(state.path, done=done, complete=done == campaign.cases)
    return ExecutionResult(
        state.path,
        campaign.cases,
        done,
        batches.cases,
        dict(counts),
        seconds,
        batches.seconds,
        batches.workers,
        batches.tasks,
        cluster.description,
    )


def _user_cluster(cluster: Cluster | None, client: Any) -> Cluster:
    """A user's :class:`distributed.Client` as a :class:`Cluster`, once it has a worker."""
    require_dask()
    if cluster is not None:
        raise InputError("cluster and client exclude each other: give one of them")
    if not isinstance(client, distributed.Client):
        raise InputError.rule("client", "be a distributed.Client", type(client).__name__)
    _wait_for_workers(client, "client", client.scheduler.address)
    return Cluster(client, f"client of scheduler {client.scheduler.address}")


class _Batches:
    """The cases left, handed out in batches of about ``task_seconds`` at the mean case time
    seen so far (one case while none is timed), and fewer towards the end, so that every
    worker finishes at about the same time."""

    def __init__(self, todo: deque[int], workers: int, task_seconds: float) -> None:
        self.todo = todo
        self.workers = workers
        self.task_seconds = task_seconds
        self.cases = 0
        self.seconds = 0.0
        self.tasks = 0

    def next(self) -> list[int]:
        """The next batch of case numbers (taken from :attr:`todo`)."""
        size = 1
        if self.cases and self.seconds > 0:
            per_task = int(self.task_seconds / (self.seconds / self.cases))
            tail = math.ceil(len(self.todo) / (_IN_FLIGHT * self.workers))
            size = max(1, min(per_task, tail))
        return [self.todo.popleft() for _ in range(min(size, len(self.todo)))]

    def record(self, rows: list[dict[str, Any]]) -> None:
        """Count finished rows and their wall time."""
        self.cases += len(rows)
        self.seconds += sum(r.get(runner.WALL) or 0.0 for r in rows)


def task_rows(
    campaign: Campaign, future: Any, batch: list[int], submit: Callable[[list[int]], None]
) -> list[dict[str, Any]]:
    """The rows of a finished task; a task whose workers died is split or its case lost."""
    if future.status == "finished":
        return future.result()
    try:
        exc = future.exception()
    except BaseException as cancelled:  # cancelled futures raise here
        exc = cancelled
    if isinstance(exc, distributed.KilledWorker) and len(batch) > 1:
        for index in batch:
            submit([index])
        return []
    if isinstance(exc, distributed.KilledWorker):
        status, reason = (
            "lost",
            (
                f"every worker that ran this case died ({exc.allowed_failures + 1} workers, the "
                f"last {exc.last_worker.address})"
            ),
        )
    else:
        status, reason = "error", f"the task failed: {type(exc).__name__}: {exc}"
    return [runner.unfinished_row(campaign, index, status, reason) for index in batch]


class _Stop:
    """A signal handler: the first SIGINT or SIGTERM asks the run to stop once the task that
    finishes next is written (:attr:`asked`); a second one stops it at once."""

    def __init__(self) -> None:
        self.asked = False

    def __call__(self, signum: int, frame: Any) -> None:
        if self.asked:
            raise KeyboardInterrupt
        self.asked = True


@contextmanager
def _stop_signals() -> Iterator[_Stop]:
    """SIGINT (Ctrl-C) and SIGTERM (as batch systems send) handled by a :class:`_Stop`."""
    stop = _Stop()
    with _signal_handler(signal.SIGINT, stop), _signal_handler(signal.SIGTERM, stop):
        yield stop


@contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored, also by the processes started meanwhile (an ignored signal stays ignored
    across ``exec``, and Python then installs no handler of its own)."""
    with _signal_handler(signal.SIGINT, signal.SIG_IGN):
        yield


@contextmanager
def _signal_handler(signum: int, handler: Any) -> Iterator[None]:
    """``handler`` for ``signum`` meanwhile (main thread only; elsewhere nothing changes)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signum, handler)
    try:
        yield
    finally:
        signal.signal(signum, previous)


__all__ = [
    "CONNECT_TIMEOUT",
    "Cluster",
    "ExecutionResult",
    "Progress",
    "connect",
    "require_dask",
    "run_campaign",
]
