"""A campaign's run in words: the line ``imdob campaign`` prints."""

from __future__ import annotations

from imdob.campaign.execute import ExecutionResult
from imdob.campaign.spec import Campaign
from imdob.campaign.summary import CampaignSummary

__all__ = ["campaign_text"]


def campaign_text(campaign: Campaign, execution: ExecutionResult, summary: CampaignSummary) -> str:
    """What ``imdob campaign`` prints: the cases in the folder by status and what this run did.

    Parameters
    ----------
    campaign : Campaign
        The campaign (:func:`imdob.campaign.spec.load_campaign`).
    execution : ExecutionResult
        What :func:`imdob.campaign.execute.run_campaign` did.
    summary : CampaignSummary
        The summary of every case in the folder (:func:`imdob.campaign.summary.summarize`).

    Returns
    -------
    str
        One line (no trailing newline).
    """
    counts = ", ".join(f"{n} {s}" for s, n in summary.status_counts.items())
    ran = (
        f"{execution.ran} run now on {execution.cluster} in {execution.seconds:.1f} s"
        if execution.ran
        else "nothing left to run"
    )
    return (
        f"campaign {campaign.name}: {execution.done} of {execution.total} cases ({counts}); {ran}"
    )
