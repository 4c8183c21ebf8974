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
