"""benchmarks/keep_campaign.py keeps what a page needs, and rerunning the campaign into the copy
regenerates the per-rollout data it left out, to the checksum."""

import hashlib
import shutil
from pathlib import Path

import pytest

import devlearn  # noqa: F401  (imported first: the checkout on the path below must not shadow the installed package)
from devlearn.campaign import load_campaign, run_campaign

ROOT = Path(__file__).resolve().parent.parent
FIG7 = ROOT / "benchmarks" / "paper_fig7.toml"


def test_a_kept_campaign_regenerates_its_rollouts(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))  # the benchmarks are scripts of the checkout, not of the package
    from benchmarks.keep_campaign import keep

    campaign = load_campaign(FIG7, profile="smoke")
    run_campaign(campaign, tmp_path / "full", progress=False)
    kept = tmp_path / "kept"
    keep(tmp_path / "full", kept)
    assert not list(kept.rglob("log.jsonl")) and not (kept / "dataset" / "evaluations").exists()
    assert sorted(p.name for p in (kept / "runs").iterdir()) == sorted(r.run_id for r in campaign.runs())
    sums = (kept / "dataset" / "evaluations.sha256").read_text().splitlines()
    assert len(sums) == campaign.n_runs

    run_campaign(campaign, kept, progress=False)  # the page's command, --out the copy
    for line in sums:
        digest, name = line.split("  ", 1)
        assert hashlib.sha256((kept / "dataset" / name).read_bytes()).hexdigest() == digest, name


def test_a_regenerated_file_with_added_metrics_checks_on_its_older_columns(tmp_path, monkeypatch):
    # records gain metrics after a study is kept: the regenerated file differs in bytes, but written
    # again without the added columns it is the kept file exactly; a changed value is a difference
    monkeypatch.syspath_prepend(str(ROOT))
    import pandas as pd

    from benchmarks.keep_campaign import ADDED_METRICS, DIFFERENT, SAME, SAME_WITHOUT_ADDED, check, keep
    from devlearn.results import parquet_bytes

    campaign = load_campaign(FIG7, profile="smoke")
    run_campaign(campaign, tmp_path / "full", progress=False)
    kept = tmp_path / "kept"
    keep(tmp_path / "full", kept)
    shutil.copytree(tmp_path / "full" / "dataset" / "evaluations", kept / "dataset" / "evaluations")
    first, second, *_ = sorted((kept / "dataset" / "evaluations").rglob("*.parquet"))
    df = pd.read_parquet(first)
    first.write_bytes(parquet_bytes(df.assign(**{ADDED_METRICS[0]: 0.5})))
    changed = df.copy()
    changed.loc[0, "fitness"] += 1e-12
    second.write_bytes(parquet_bytes(changed.assign(**{ADDED_METRICS[0]: 0.5})))
    found = check(kept)
    rel = {f: str(f.relative_to(kept / "dataset")) for f in (first, second)}
    assert found[rel[first]] == SAME_WITHOUT_ADDED and found[rel[second]] == DIFFERENT
    assert sum(w == SAME for w in found.values()) == len(found) - 2


def test_an_unfinished_campaign_is_refused(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))
    from benchmarks.keep_campaign import keep

    campaign = load_campaign(FIG7, profile="smoke")
    run_campaign(campaign, tmp_path / "full", progress=False)
    (tmp_path / "full" / "runs" / campaign.runs()[0].run_id / "summary.json").unlink()
    with pytest.raises(SystemExit, match="unfinished"):
        keep(tmp_path / "full", tmp_path / "kept")
    shutil.rmtree(tmp_path / "full")
