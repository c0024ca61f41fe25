"""A small campaign on a local Dask cluster: sigma x payload, two workers, a report.

Writes a campaign file (two sigmas, three random tip payloads, 2 s runs of the paper's arm),
runs its 6 cases on a ``distributed.LocalCluster`` of two workers through a client of one's
own (``client=``), writes the report (Markdown, HTML, figures) into ``--out`` (default: a
temporary folder) and shows the median steady-state error per sigma as a pandas table.
Needs the ``campaign`` extra (``pip install "imdob[campaign]"``) and pandas.

    python examples/campaign_dask.py --out campaign
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from distributed import Client, LocalCluster

from imdob.campaign import execute, runner, store
from imdob.campaign.report import write_report
from imdob.campaign.spec import load_campaign
from imdob.campaign.summary import summarize

CAMPAIGN = """
name = "sigma_payload"
scenario = "short.toml"
samples = 3
outputs = ["simulation"]
[grid]
sigma = [0.03, 0.01]
[random]
"plant.actual.payload" = { distribution = "uniform", low = 0, high = 0.5 }
"""


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "short.toml").write_text("[simulation]\nt_final = 2.0\nsamples = 2001\n")
    (out / "campaign.toml").write_text(CAMPAIGN)
    campaign = load_campaign(out / "campaign.toml")
    results, columns = out / "results", runner.columns(campaign)
    state = store.inspect_folder(results, campaign.fingerprint, columns, resume=False)
    local = LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address="127.0.0.1:0")
    with local as cluster, Client(cluster) as client:
        print(f"dashboard {client.dashboard_link}")
        execution = execute.run_campaign(campaign, state, client=client)
    summary = summarize(campaign, store.load_table(results / store.RESULTS, columns), results)
    write_report(campaign, summary, execution)
    print(execution, summary, sep="\n\n")
    errors = next(m for m in summary.maps if m.name == "ss_max_error")
    print(errors.to_pandas(), f"\nreport: {results / 'report.html'}")


if __name__ == "__main__":  # Dask's workers import this file: run only when executed
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="folder of the campaign (default: temporary)")
    args = parser.parse_args()
    main(args.out or Path(tempfile.mkdtemp(prefix="imdob-campaign-")))
