"""Campaigns on a real local Dask cluster (2 worker processes): killed workers, interrupts,
``--resume``, schedulers by address and by file, and the command line end to end.

Every run must give the same table as one uninterrupted run (wall-time columns aside).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from campaign_files import SHORT, SMALL, without_timings, write_campaign

from imdob.campaign import execute, runner
from imdob.campaign.spec import load_campaign
from imdob.campaign.store import RESULTS, inspect_folder, read_rows
from imdob.cli import main
from imdob.errors import InputError

distributed = pytest.importorskip("distributed")

#: 2 x 2 grid x 6 draws = 24 cases: long enough to kill a worker in the middle.
MEDIUM = SMALL.replace("samples = 3", "samples = 6")


@pytest.fixture(scope="module")
def cluster():
    with execute.connect(workers=2) as c:
        yield c


@pytest.fixture(scope="module")
def reference(cluster, tmp_path_factory) -> list[list[str]]:
    """The table of one uninterrupted run of MEDIUM."""
    folder = tmp_path_factory.mktemp("reference")
    campaign = load_campaign(write_campaign(folder, MEDIUM))
    state = inspect_folder(
        folder / "out", campaign.fingerprint, runner.columns(campaign), resume=False
    )
    # batches of about 60 s at the mean case time: cases of 0.06-0.7 s (the wall time of a
    # loaded machine) are batched whatever the load
    result = execute.run_campaign(campaign, state, cluster, task_seconds=60.0)
    assert result.complete and result.ran == 24 and result.status_counts == {"ok": 24}
    assert result.tasks < 24  # short cases are batched
    return without_timings((folder / "out" / RESULTS).read_text())


def _run(campaign, out: Path, cluster, *, resume: bool = False, progress=None):
    state = inspect_folder(out, campaign.fingerprint, runner.columns(campaign), resume=resume)
    return execute.run_campaign(campaign, state, cluster, progress=progress)


def test_the_table_is_complete_and_in_case_order(reference):
    assert [int(row[0]) for row in reference[1:]] == list(range(24))


def test_a_worker_killed_mid_run_loses_nothing(tmp_path, cluster, reference):
    campaign = load_campaign(write_campaign(tmp_path, MEDIUM))
    pids = cluster.worker_pids()
    killed: list[int] = []

    def kill_one(progress):
        if not killed:
            killed.append(next(iter(pids.values())))
            os.kill(killed[0], signal.SIGKILL)

    result = _run(campaign, tmp_path / "out", cluster, progress=kill_one)
    assert killed and result.complete and result.status_counts == {"ok": 24}
    assert without_timings((tmp_path / "out" / RESULTS).read_text()) == reference
    cluster.client.wait_for_workers(2, timeout=60)
    assert killed[0] not in cluster.worker_pids().values()  # the nanny started a new one


def test_an_interrupted_campaign_resumes_where_it_stopped(tmp_path, cluster, reference):
    campaign = load_campaign(write_campaign(tmp_path, MEDIUM))
    out = tmp_path / "out"
    seen: list[int] = []

    def interrupt(progress):
        seen.append(progress.done)
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        _run(campaign, out, cluster, progress=interrupt)
    before = read_rows(out / RESULTS, runner.columns(campaign))
    assert len(before) == seen[-1] and 0 < len(before) < 24
    with pytest.raises(Exception, match="pass --resume to continue it"):
        _run(campaign, out, cluster)
    result = _run(campaign, out, cluster, resume=True)
    assert result.ran == 24 - len(before) and result.complete
    assert without_timings((out / RESULTS).read_text()) == reference


@pytest.mark.slow  # a campaign and two reports of it: about 15 s
def test_command_line_on_a_running_scheduler(tmp_path, cluster, capsys, reference):
    path = write_campaign(tmp_path, MEDIUM)
    out = tmp_path / "out"
    address = cluster.client.scheduler.address
    args = ["campaign", str(path), "--out", str(out), "--scheduler", address, "--json"]
    assert main([*args, "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    data = json.loads(captured.out)
    assert data["done"] == data["ran"] == 24 and data["complete"]
    assert data["cluster"] == f"scheduler {address}"
    assert str(out / "report.html") in data["files"]
    assert without_timings((out / RESULTS).read_text()) == reference
    assert main(args) == 2
    assert "pass --resume to continue it" in capsys.readouterr().err
    # a complete campaign resumed: nothing to run, the report is written again
    assert main([*args, "--resume"]) == 0
    assert json.loads(capsys.readouterr().out)["ran"] == 0
    scheduler_file = tmp_path / "scheduler.json"
    scheduler_file.write_text(json.dumps({"address": address}))
    one = write_campaign(tmp_path / "one", 'scenario = "short.toml"\noutputs = ["simulation"]\n')
    other = ["campaign", str(one), "--out", str(tmp_path / "other"), "--quiet"]
    assert main([*other, "--scheduler-file", str(scheduler_file)]) == 0
    assert f"1 of 1 cases (1 ok); 1 run now on scheduler {address} (from {scheduler_file})" in (
        capsys.readouterr().out
    )


def test_run_campaign_takes_a_client_of_ones_own(tmp_path, cluster, reference):
    """``client=``: a :class:`distributed.Client` of a LocalCluster the user started."""
    campaign = load_campaign(write_campaign(tmp_path, MEDIUM))
    columns = runner.columns(campaign)
    state = inspect_folder(tmp_path / "out", campaign.fingerprint, columns, resume=False)
    client = cluster.client  # a distributed.Client of a distributed.LocalCluster
    result = execute.run_campaign(campaign, state, client=client)
    assert result.complete and result.status_counts == {"ok": 24}
    assert result.cluster == f"client of scheduler {client.scheduler.address}"
    assert without_timings((tmp_path / "out" / RESULTS).read_text()) == reference
    assert client.status == "running"  # the user's client stays open
    with pytest.raises(InputError, match="cluster and client exclude each other"):
        execute.run_campaign(campaign, state, cluster, client=client)
    with pytest.raises(InputError, match=r"client must be a distributed\.Client, got 'str'"):
        execute.run_campaign(campaign, state, client=client.scheduler.address)


def test_the_local_dashboard_serves_its_pages(cluster):
    """bokeh is in the ``campaign`` extra: the dashboard shows its pages, not "Dask needs
    bokeh"; it listens on this machine only."""
    assert cluster.dashboard.startswith("http://127.0.0.1:")
    with urllib.request.urlopen(cluster.dashboard, timeout=30) as page:
        body = page.read().decode()
    assert page.status == 200 and "Dask needs" not in body and "Dask Diagnostic UI" in body


def test_the_command_line_prints_the_dashboard_of_its_local_cluster(tmp_path, capsys):
    path = write_campaign(tmp_path, 'scenario = "short.toml"\noutputs = ["simulation"]\n')
    assert main(["campaign", str(path), "--out", str(tmp_path / "out"), "--workers", "1"]) == 0
    lines = capsys.readouterr().err.splitlines()
    dashboard = [line for line in lines if "dashboard" in line]
    assert len(dashboard) == 1 and dashboard[0].startswith(
        "imdob campaign: dashboard http://127.0.0.1:"
    )
    assert lines.index(dashboard[0]) < next(i for i, x in enumerate(lines) if "cases to run" in x)


def test_a_case_that_kills_its_workers_is_a_lost_row(tmp_path):
    """A task whose workers all died (KilledWorker) is split into single cases; a single case
    that kills its workers is a row with status ``lost``; any other task failure is ``error``."""
    from types import SimpleNamespace

    campaign = load_campaign(write_campaign(tmp_path))
    last = SimpleNamespace(address="tcp://127.0.0.1:1")
    killed = distributed.KilledWorker("run_batch-1", last, 3)

    def failed(exc):
        def exception():
            return exc

        return SimpleNamespace(status="error", exception=exception)

    resubmitted: list[list[int]] = []
    assert execute.task_rows(campaign, failed(killed), [4, 5], resubmitted.append) == []
    assert resubmitted == [[4], [5]]
    (row,) = execute.task_rows(campaign, failed(killed), [4], resubmitted.append)
    assert row["status"] == "lost" and row["case"] == 4
    assert row["reason"] == (
        "every worker that ran this case died (4 workers, the last tcp://127.0.0.1:1)"
    )
    (row,) = execute.task_rows(campaign, failed(MemoryError("x")), [6], resubmitted.append)
    assert (row["status"], row["reason"]) == ("error", "the task failed: MemoryError: x")


def test_an_unreachable_scheduler_is_bad_input(tmp_path, capsys):
    path = write_campaign(tmp_path)
    out = tmp_path / "out"
    started = time.perf_counter()
    assert main(["campaign", str(path), "--out", str(out), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert time.perf_counter() - started < execute.CONNECT_TIMEOUT + 5
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith(
        "imdob: error: --scheduler must name a running Dask scheduler, got 'tcp://127.0.0.1:9':"
        " no answer within 5 s"
    )
    assert not out.exists()
    assert main(["campaign", str(path), "--out", str(out), "--scheduler-file", "nope.json"]) == 2
    assert "--scheduler-file must be an existing file, got 'nope.json'" in capsys.readouterr().err
    assert main(["campaign", str(path), "--out", str(out), "--workers", "0"]) == 2
    assert "--workers must be >= 1, got 0" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.slow
def test_ctrl_c_on_the_command_line_then_resume(tmp_path, cluster):
    """The real thing: ``python -m imdob campaign`` on its own local cluster, Ctrl-C (SIGINT to
    the whole process group, as a terminal sends it) while cases run, then ``--resume``."""
    longer = SHORT.replace("t_final = 1.0", "t_final = 4.0").replace("1001", "4001")
    path = write_campaign(tmp_path / "run", MEDIUM, scenario=longer)  # cases of about 0.1 s
    _run(
        load_campaign(write_campaign(tmp_path / "ref", MEDIUM, scenario=longer)),
        tmp_path / "ref" / "out",
        cluster,
    )
    reference = without_timings((tmp_path / "ref" / "out" / RESULTS).read_text())
    out = tmp_path / "out"
    command = [
        sys.executable,
        "-m",
        "imdob",
        "campaign",
        str(path),
        "--out",
        str(out),
        "--workers",
        "2",
    ]
    process = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    deadline = time.monotonic() + 120
    results = out / RESULTS
    while time.monotonic() < deadline and process.poll() is None:
        if results.exists() and results.read_text().count("\n") >= 3:  # header and 2 rows
            os.killpg(process.pid, signal.SIGINT)
            break
        time.sleep(0.05)
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, (stdout, stderr)
    assert stdout == "", stdout
    assert "Traceback" not in stderr, stderr  # the workers ignore the terminal's Ctrl-C
    assert stderr.endswith("continue with --resume\nimdob: interrupted\n"), stderr
    rows = results.read_text().count("\n") - 1
    assert 2 <= rows < 24, stderr
    done = subprocess.run(
        [*command, "--resume", "--quiet"], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert f"{24 - rows} run now" in done.stdout, done.stdout
    assert without_timings(results.read_text()) == reference
