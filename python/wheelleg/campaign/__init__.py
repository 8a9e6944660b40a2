"""Robustness campaigns: randomized robots and disturbances over scenarios, on a local pool or Ray,
with a report of where the controller fails (file format: wheelleg.campaign.spec)."""

from wheelleg.campaign.results import ResultsDir
from wheelleg.campaign.runner import BACKENDS, BackendUnavailable, Tally, execute, rerun_command, run_campaign
from wheelleg.campaign.sampling import Run, make_run
from wheelleg.campaign.spec import Campaign, CampaignError, load_campaign
from wheelleg.campaign.stats import wilson_interval

__all__ = [
    "BACKENDS", "BackendUnavailable", "Campaign", "CampaignError", "ResultsDir", "Run", "Tally", "execute",
    "load_campaign", "make_run", "rerun_command", "run_campaign", "wilson_interval",
]  # fmt: skip
