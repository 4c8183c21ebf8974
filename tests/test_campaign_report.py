"""The smoke campaign and its report end to end (what CI runs): the dataset, the figures and the
tables exist and hold the numbers of the run records."""

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from devlearn.campaign import Execution, load_campaign, load_table, run_campaign
from devlearn.cli import main
from devlearn.errors import DamagedError, DevlearnWarning
from devlearn.report import make_report

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"
FIG7 = BENCH / "paper_fig7.toml"


def _records(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "log.jsonl").read_text().splitlines()]


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig7") / "smoke"
    assert main(["campaign", str(FIG7), "--profile", "smoke", "--out", str(out), "--no-progress"]) == 0
    return out


def test_campaign_directory_and_partitioned_dataset(smoke):
    c = load_campaign(FIG7, profile="smoke")
    runs = c.runs()
    assert len(runs) == 2 * len(c.cases) == 10  # four cases and the ungated baseline, 2 seeds
    for r in runs:
        rd = smoke / "runs" / r.run_id
        assert (rd / "summary.json").exists()
        for table in ("evaluations", "iterations", "runs"):
            assert (smoke / "dataset" / table / f"optimizer={r.optimizer}" / f"case={r.case}" / f"{r.run_id}.parquet").exists()
    ev = load_table(smoke / "dataset", "evaluations")
    its = load_table(smoke / "dataset", "iterations")
    assert set(ev["optimizer"]) == {"hill-climber"} and set(ev["case"]) == set(c.cases)
    assert "params" not in ev.columns  # parameter vectors stay in the run directories
    # every rollout of every log is in the dataset, with the same numbers
    for r in runs:
        rows = _records(smoke / "runs" / r.run_id)
        got = ev[ev["run_id"] == r.run_id].sort_values("evaluation")
        want = [c for row in rows for c in row["candidates"]]
        assert len(got) == len(want) == 12 + 4 * 6
        np.testing.assert_array_equal(got["fitness"].to_numpy(), [np.nan if c["fitness"] is None else c["fitness"] for c in want])
        assert list(got["status"]) == [c["status"] for c in want]
        got_it = its[its["run_id"] == r.run_id].sort_values("iteration")
        assert list(got_it["psi_next"]) == [row["psi_next"] for row in rows]
    status = json.loads((smoke / "status.json").read_text())
    assert status["complete"] == status["total"] == 10 and not status["failed"]


def test_rerun_skips_and_changed_campaign_is_refused(smoke, tmp_path, capsys):
    before = {p: p.stat().st_mtime_ns for p in (smoke / "dataset").rglob("*.parquet")}
    assert main(["campaign", str(FIG7), "--profile", "smoke", "--out", str(smoke), "--no-progress"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["skipped"] == 10 and out["completed"] == 0
    assert before == {p: p.stat().st_mtime_ns for p in (smoke / "dataset").rglob("*.parquet")}
    # another profile (another grid) against the same directory: refused, saying what changed
    code = main(["campaign", str(FIG7), "--profile", "quick", "--out", str(smoke), "--no-progress"])
    count, err = capsys.readouterr().err.split("\n", 1)  # how many runs, then the refusal in one line
    assert count.startswith("devlearn: campaign paper_fig7 (profile quick): ") and code == 2 and err.count("\n") == 1
    quick = load_campaign(FIG7, profile="quick")
    assert f"iterations: 4 -> {quick.iterations}" in err and f"seeds: [0, 1] -> {list(quick.seeds)}" in err
    assert "oracle: 'synthetic' -> 'acroban'" in err
    edited = tmp_path / "edited.toml"
    edited.write_text(FIG7.read_text().replace("initial_samples = 12", "initial_samples = 13"))
    code = main(["campaign", str(edited), "--profile", "smoke", "--out", str(smoke), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and "optimizers.hill-climber.options.initial_samples: 12 -> 13" in err


def test_report_files_and_numbers_match_the_records(smoke, tmp_path):
    res = make_report(smoke, tmp_path / "report", n_resamples=500)
    for name in ("best_vs_iteration", "best_vs_rollouts", "fall_rate", "psi", "released_joints", "ecdf_targets"):
        png = res.path / "figures" / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000
        assert (res.path / "figures" / f"{name}.csv").exists()
    md = (res.path / "report.md").read_text()
    html = (res.path / "report.html").read_text()
    assert "Power: with these numbers of runs" in md  # 2 seeds per case: no test can pass Holm
    for fig in ("figures/best_vs_iteration.png", "figures/ecdf_targets.png"):
        assert f"]({fig})" in md and f'src="{fig}"' in html
    assert "<li>oracle: <code>synthetic</code>" in html and "`" not in html

    c = load_campaign(FIG7, profile="smoke")
    summaries = {r.run_id: json.loads((smoke / "runs" / r.run_id / "summary.json").read_text()) for r in c.runs()}
    summary = pd.read_csv(res.path / "tables" / "summary.csv")
    curves = pd.read_csv(res.path / "figures" / "best_vs_iteration.csv")
    falls = pd.read_csv(res.path / "figures" / "fall_rate.csv")
    psi = pd.read_csv(res.path / "figures" / "psi.csv")
    for case in c.cases:
        ids = [r.run_id for r in c.runs() if r.case == case]
        best = np.array([summaries[i]["best_fitness"] if summaries[i]["best_fitness"] is not None else -np.inf for i in ids])
        row = summary[summary["case"] == case].iloc[0]
        assert row["runs"] == len(ids)
        assert row["best_median"] == pytest.approx(np.median(best), abs=1e-15)
        assert row["best_low"] <= row["best_median"] <= row["best_high"]
        assert (row["best_low"], row["best_high"], row["best_band"]) == (min(best), max(best), "range")  # 2 seeds: a range
        assert row["fall_rate_mean"] == pytest.approx(np.mean([summaries[i]["fall_rate"] for i in ids]))
        assert row["psi_median"] == pytest.approx(np.median([summaries[i]["psi_final"] for i in ids]))
        # the Markdown table shows the same median
        assert f"| hill-climber | {len(ids)} | {row['best_median']:.3f} [" in md.split(f"### {case}")[1]
        assert f"| hill-climber | {case} | {len(ids)} | {row['best_median']:.3f} [" in md.split("## Overview")[1]
        # the learning curve ends at the median of the runs' final best; psi at the median final psi
        cur = curves[(curves["panel"] == "hill-climber") & (curves["line"] == case)].sort_values("x")
        assert cur["x"].iloc[-1] == 4 and cur["median"].iloc[-1] == pytest.approx(np.median(best), abs=1e-15)
        p = psi[(psi["line"] == case)].sort_values("x")
        assert p["median"].iloc[-1] == pytest.approx(row["psi_median"])
        # fall rate at iteration 0 (no smoothing history): median over runs of the initial batch's fall rate
        f0 = [_records(smoke / "runs" / i)[0]["fall_rate"] for i in ids]
        assert falls[(falls["line"] == case) & (falls["x"] == 0)]["median"].iloc[0] == pytest.approx(np.median(f0))

    tests = pd.read_csv(res.path / "tables" / "tests.csv")
    t = tests[(tests["metric"] == "final best distance") & (tests["A"] == "case1") & (tests["B"] == "case2")].iloc[0]
    b1 = [summaries[r.run_id]["best_fitness"] for r in c.runs() if r.case == "case1"]
    b2 = [summaries[r.run_id]["best_fitness"] for r in c.runs() if r.case == "case2"]
    assert None not in b1 + b2  # every smoke run had a rollout that stayed up
    want_a12 = np.mean([(x > y) + 0.5 * (x == y) for x in b1 for y in b2])
    assert t["A12"] == pytest.approx(want_a12)
    assert len(tests[tests["metric"] == "final best distance"]) == math.comb(len(c.cases), 2)

    # provenance: the git commit and versions recorded by every run are stated
    manifest = json.loads((smoke / "runs" / c.runs()[0].run_id / "manifest.json").read_text())
    prov = manifest["provenance"]
    assert f"devlearn: {prov['devlearn']}" in md and str(prov["git_commit"]) in md
    assert f"numpy {prov['libraries']['numpy']}" in md and manifest["config_hash"] in md


def test_first_hits_and_ecdf_are_those_of_the_logs(smoke, tmp_path):
    res = make_report(smoke, tmp_path / "r", formats=("md",), targets=(0.005, 0.01), n_resamples=200)
    hits = pd.read_csv(res.path / "tables" / "first_hits.csv")
    for run_id, g in hits.groupby("run_id"):
        cands = [c for row in _records(smoke / "runs" / run_id) for c in row["candidates"]]
        for t, got in zip(g["target"], g["rollouts"]):
            want = next((c["evaluation"] + 1 for c in cands if c["status"] == "ok" and c["fitness"] >= t), math.nan)
            assert (math.isnan(want) and math.isnan(got)) or got == want
    ecdf = pd.read_csv(res.path / "figures" / "ecdf_targets.csv")
    for case, g in hits.groupby("case"):
        e = ecdf[ecdf["line"] == case].sort_values("x")
        final = g["rollouts"].notna().mean()  # pairs ever reached
        assert e["median"].iloc[-1] == pytest.approx(final)
        assert (np.diff(e["median"].to_numpy()) >= 0).all()


@pytest.mark.slow
def test_parallel_runs_and_cli_report(smoke, tmp_path, capsys):
    """Runs driven concurrently (threads sharing one executor) give the same records; the CLI report works."""
    c = load_campaign(FIG7, profile="smoke")
    out = tmp_path / "par"
    run_campaign(c, out, execution=Execution(parallel_runs=3, chunks=2))
    for r in c.runs():
        for f in ("log.jsonl", "evaluations.parquet", "iterations.parquet", "best.json"):
            assert (out / "runs" / r.run_id / f).read_bytes() == (smoke / "runs" / r.run_id / f).read_bytes()
    for p in (smoke / "dataset").rglob("*.parquet"):
        assert (out / p.relative_to(smoke)).read_bytes() == p.read_bytes()
    shutil.rmtree(out / "report", ignore_errors=True)
    assert main(["report", str(out), "--format", "html", "--resamples", "200"]) == 0
    assert (out / "report" / "report.html").exists() and not (out / "report" / "report.md").exists()
    capsys.readouterr()
    assert main(["report", str(tmp_path / "nothing")]) == 2
    assert "does not exist" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["report", str(tmp_path / "empty")]) == 2
    assert "campaign.json" in capsys.readouterr().err


def test_report_of_an_unfinished_campaign_says_so(smoke, tmp_path):
    part = tmp_path / "part"
    shutil.copytree(smoke, part, ignore=shutil.ignore_patterns("report"))
    victim = load_campaign(FIG7, profile="smoke").runs()[-1]
    for table in ("evaluations", "iterations", "runs"):
        (part / "dataset" / table / f"optimizer={victim.optimizer}" / f"case={victim.case}" / f"{victim.run_id}.parquet").unlink()
    with pytest.raises(DamagedError, match=f"1 of 10 runs are missing or damaged: {victim.run_id} "):
        make_report(part, formats=("md",), n_resamples=200)
    with pytest.warns(DevlearnWarning, match=victim.run_id):
        res = make_report(part, formats=("md",), n_resamples=200, allow_incomplete=True)
    md = (res.path / "report.md").read_text()
    assert "9 of 10 runs complete (the results below cover the complete runs only" in md
    appendix = md.split("## Appendix: runs")[1]
    assert victim.run_id not in appendix and len(pd.read_csv(res.path / "tables" / "runs.csv")) == 9


def test_load_table_lines_up_runs_with_different_metrics(tmp_path):
    a = tmp_path / "evaluations" / "optimizer=x" / "case=case1"
    b = tmp_path / "evaluations" / "optimizer=y" / "case=none"
    a.mkdir(parents=True)
    b.mkdir(parents=True)
    pd.DataFrame({"run_id": ["r1"], "seed": [0], "evaluation": [0], "metric.a": [1.5]}).to_parquet(a / "r1.parquet")
    pd.DataFrame({"run_id": ["r2"], "seed": [0], "evaluation": [0], "metric.b": [2.5]}).to_parquet(b / "r2.parquet")
    (a / ".r3.parquet.tmp").write_bytes(b"torn")  # a temp file left by a kill: ignored
    df = load_table(tmp_path, "evaluations")
    assert list(df["optimizer"]) == ["x", "y"] and list(df["case"]) == ["case1", "none"]
    assert df["metric.a"].tolist()[0] == 1.5 and math.isnan(df["metric.a"].tolist()[1])
    assert math.isnan(df["metric.b"].tolist()[0]) and df["metric.b"].tolist()[1] == 2.5
    assert load_table(tmp_path, "runs").empty


@pytest.mark.slow
def test_report_keeps_the_campaign_files_order(tmp_path):
    from devlearn.campaign import parse_campaign
    from devlearn.report import load_campaign_data

    c = parse_campaign({"grid": {"oracle": "synthetic", "cases": ["case4", "case1"], "seeds": 2, "iterations": 1,
                                 "optimizers": [{"name": "random-search", "options": {"batch_size": 3}},
                                                {"name": "hill-climber", "options": {"initial_samples": 3, "batch_size": 3}}]}})
    run_campaign(c, tmp_path / "c")
    data = load_campaign_data(tmp_path / "c")
    assert data.algorithms == ["random-search", "hill-climber"] and data.cases == ["case4", "case1"]
    res = make_report(tmp_path / "c", formats=("md",), n_resamples=200)
    md = (res.path / "report.md").read_text()
    assert md.index("`random-search` = random-search") < md.index("`hill-climber` = hill-climber")
    overview = md.split("## Overview")[1].split("##")[0]
    assert overview.index("| random-search | case4 |") < overview.index("| hill-climber | case4 |") < overview.index(
        "| random-search | case1 |")
    assert "## Comparisons between optimizers (exploratory)" in md
