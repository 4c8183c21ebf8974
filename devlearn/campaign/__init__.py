"""Benchmark campaigns: a TOML grid of runs, executed resumably on a local pool or Dask, and
consolidated into a Parquet dataset partitioned by optimizer and case.

>>> from devlearn.campaign import load_campaign, run_campaign      # doctest: +SKIP
>>> c = load_campaign("benchmarks/paper_fig7.toml", profile="smoke")
>>> run_campaign(c, "out/fig7-smoke")

See ``docs/campaigns.md``, :mod:`.spec` (file format), :mod:`.engine` (execution, resume, repair),
:mod:`.directory` (its files and seals), :mod:`.dataset` (the Parquet layout), :mod:`.reevaluate` (a
run's points re-scored under conditions) and :mod:`.reevaluations` (every run's, resumable).
"""

from .dataset import load_table
from .engine import CampaignDirectory, CampaignInterrupted, CampaignResult, open_executor, run_campaign
from .reevaluate import reevaluate_run
from .reevaluations import ReevaluationResult, load_reevaluation, reevaluate_campaign, reevaluate_one
from .spec import Campaign, Component, Execution, RunSpec, load_campaign, parse_campaign

__all__ = [
    "Campaign", "CampaignDirectory", "CampaignInterrupted", "CampaignResult", "Component", "Execution",
    "ReevaluationResult", "RunSpec", "load_campaign", "load_reevaluation", "load_table", "open_executor",
    "parse_campaign", "reevaluate_campaign", "reevaluate_one", "reevaluate_run", "run_campaign",
]
