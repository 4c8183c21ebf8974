"""Reports of a campaign: learning curves with bands (a bootstrap 95 % CI from 5 seeds, the range
below), fall rates, psi, runtime ECDFs, per-case tables and Mann-Whitney U / Holm / A12 tests, as
Markdown and HTML with PNG and SVG figures.

>>> from devlearn.report import make_report      # doctest: +SKIP
>>> make_report("out/fig7-smoke").files["report.md"]
"""

from .build import DEFAULT_TARGETS, ReportResult, make_report
from .data import CampaignData, load_campaign_data
from .stats import a12, bootstrap_median_ci, ecdf_of_hits, ert, first_hits, holm, median_band, pairwise_tests

__all__ = [
    "CampaignData", "DEFAULT_TARGETS", "ReportResult", "a12", "bootstrap_median_ci", "ecdf_of_hits", "ert",
    "first_hits", "holm", "load_campaign_data", "make_report", "median_band", "pairwise_tests",
]
