"""A campaign directory accepts a grid that only adds cells: finished runs are kept byte for byte."""

from __future__ import annotations

import json

import pytest

from devlearn.campaign import parse_campaign, run_campaign
from devlearn.errors import ConfigError


def grid(optimizers, seeds=1, iterations=2):
    return {
        "campaign": {"name": "extend-test"},
        "grid": {"oracle": "synthetic", "cases": ["case1"], "seeds": seeds, "iterations": iterations,
                 "optimizers": [{"name": n, "options": {"batch_size": 4} if n != "hill-climber" else
                                 {"initial_samples": 6, "batch_size": 3}} for n in optimizers]},
        "execution": {"workers": 1},
    }


def test_adding_an_optimizer_and_seeds_keeps_the_finished_runs(tmp_path, capsys):
    out = tmp_path / "c"
    run_campaign(parse_campaign(grid(["hill-climber"])), out)
    first = (out / "runs" / "hill-climber__gradient__case1__seed0" / "log.jsonl").read_bytes()
    created = json.loads((out / "campaign.json").read_text())["created"]
    res = run_campaign(parse_campaign(grid(["hill-climber", "random-search"], seeds=2)), out)
    assert len(res.skipped) == 1 and len(res.completed) == 3
    assert "extended by optimizers random-search, seeds 1" in capsys.readouterr().err
    assert (out / "runs" / "hill-climber__gradient__case1__seed0" / "log.jsonl").read_bytes() == first
    record = json.loads((out / "campaign.json").read_text())
    assert record["created"] == created and record["extended"][0]["added"] == ["optimizers random-search", "seeds 1"]
    assert len(record["runs"]) == 4
    # the same records as a campaign that had the whole grid from the start
    whole = tmp_path / "w"
    run_campaign(parse_campaign(grid(["hill-climber", "random-search"], seeds=2)), whole)
    for run in record["runs"]:
        assert (out / "runs" / run / "log.jsonl").read_bytes() == (whole / "runs" / run / "log.jsonl").read_bytes()


def test_changing_anything_else_is_still_another_grid(tmp_path):
    out = tmp_path / "c"
    run_campaign(parse_campaign(grid(["hill-climber"])), out)
    with pytest.raises(ConfigError, match="another grid: iterations: 2 -> 3"):
        run_campaign(parse_campaign(grid(["hill-climber"], iterations=3)), out)
    changed = grid(["hill-climber"])
    changed["grid"]["optimizers"][0]["options"]["batch_size"] = 5
    with pytest.raises(ConfigError, match="another grid"):
        run_campaign(parse_campaign(changed), out)


def test_a_finished_run_trimmed_to_its_manifest_and_summary_is_kept_as_its_dataset_holds_it(tmp_path, capsys):
    """How a study's pages keep a campaign: run directories without log or checkpoint, the records in
    the dataset, no seals. Extending it keeps those records byte for byte and does not rerun them."""
    out = tmp_path / "c"
    run_campaign(parse_campaign(grid(["hill-climber"])), out)
    run_id = "hill-climber__gradient__case1__seed0"
    for name in ("log.jsonl", "checkpoint.pkl", "evaluations.parquet", "iterations.parquet", "seal.json"):
        (out / "runs" / run_id / name).unlink(missing_ok=True)
    for seal in (out / "verified").iterdir():
        seal.unlink()
    dataset = {f: f.read_bytes() for f in (out / "dataset").rglob("*.parquet")}
    res = run_campaign(parse_campaign(grid(["hill-climber"], seeds=2)), out)
    assert res.skipped == [run_id] and len(res.completed) == 1
    assert all(f.read_bytes() == data for f, data in dataset.items())
    assert (out / "verified" / f"{run_id}.json").is_file()
    assert not (out / "runs" / run_id / "log.jsonl").exists()


def test_a_trimmed_run_whose_dataset_is_damaged_is_run_again_not_rebuilt_from_nothing(tmp_path):
    out = tmp_path / "c"
    run_campaign(parse_campaign(grid(["hill-climber"])), out)
    run_id = "hill-climber__gradient__case1__seed0"
    reference = {f.relative_to(out): f.read_bytes() for f in (out / "dataset").rglob("*.parquet")}
    for name in ("log.jsonl", "checkpoint.pkl"):
        (out / "runs" / run_id / name).unlink()
    (out / "verified" / f"{run_id}.json").unlink()
    its = next((out / "dataset" / "iterations").rglob(f"{run_id}.parquet"))
    its.write_bytes(b"not parquet")
    res = run_campaign(parse_campaign(grid(["hill-climber"])), out)
    assert res.repaired == [run_id] and res.completed == [run_id]
    for rel, data in reference.items():
        if "runs" not in rel.parts[1:2]:  # the runs row records the wall time
            assert (out / rel).read_bytes() == data, rel
