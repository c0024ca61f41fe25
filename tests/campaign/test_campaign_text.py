"""imdob.campaign.text: the line ``imdob campaign`` prints is the execution's and summary's."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

from imdob.campaign.execute import ExecutionResult
from imdob.campaign.text import campaign_text


def test_campaign_text_counts_and_what_ran():
    campaign = SimpleNamespace(name="sweep")
    summary = SimpleNamespace(status_counts={"ok": 5, "diverged": 2})
    ran = ExecutionResult(Path("out"), total=9, done=7, ran=3, seconds=12.34, cluster="local")
    assert campaign_text(campaign, ran, summary) == (  # type: ignore[arg-type]
        "campaign sweep: 7 of 9 cases (5 ok, 2 diverged); 3 run now on local in 12.3 s"
    )
    resumed = ExecutionResult(Path("out"), total=9, done=9, ran=0)
    assert campaign_text(campaign, resumed, summary).endswith(  # type: ignore[arg-type]
        "9 of 9 cases (5 ok, 2 diverged); nothing left to run"
    )
