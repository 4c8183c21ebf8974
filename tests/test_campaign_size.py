"""A campaign's size: counted from its axes before any run is built, said on stderr before the runs
are validated, and a grid beyond the limit refused in one line, fast, unless --max-runs allows it."""

import time

import pytest

from devlearn.campaign import load_campaign, parse_campaign, run_campaign
from devlearn.campaign import spec as spec_module
from devlearn.campaign.spec import MAX_RUNS
from devlearn.cli import main
from devlearn.errors import ConfigError

GRID = """
[campaign]
name = "many"

[grid]
oracle = "synthetic"
cases = ["case1", "case2"]
seeds = {seeds}
iterations = 1

[[grid.optimizers]]
name = "hill-climber"
options = {{ initial_samples = 4, batch_size = 2 }}
"""


def _file(tmp_path, seeds: int):
    f = tmp_path / "many.toml"
    f.write_text(GRID.format(seeds=seeds))
    return f


def test_a_huge_grid_is_counted_from_its_axes_without_building_its_runs(tmp_path, monkeypatch):
    built = []
    real = spec_module.RunConfig

    def counting(*args, **kwargs):
        built.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(spec_module, "RunConfig", counting)
    t0 = time.perf_counter()
    c = load_campaign(_file(tmp_path, 250_000))
    assert time.perf_counter() - t0 < 2.0
    assert c.n_runs == 500_000 and len(built) <= 2  # one run per cell is checked, not one per seed
    assert c.size_text() == "1 optimizer x 1 schedule x 2 cases x 250000 seeds"


def test_a_grid_beyond_the_limit_is_refused_fast_in_one_line_naming_the_count_and_the_flag(tmp_path, capsys):
    f = _file(tmp_path, 250_000)
    t0 = time.perf_counter()
    code = main(["campaign", str(f), "--out", str(tmp_path / "out"), "--no-progress"])
    elapsed = time.perf_counter() - t0
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    assert "500000 runs" in err and f"limit of {MAX_RUNS}" in err and "--max-runs 500000" in err
    assert elapsed < 2.0, elapsed
    assert not (tmp_path / "out").exists()


def test_the_python_api_refuses_a_huge_grid_too(tmp_path):
    c = load_campaign(_file(tmp_path, 250_000))
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match="--max-runs 500000"):
        run_campaign(c, tmp_path / "out")
    assert time.perf_counter() - t0 < 2.0 and not (tmp_path / "out").exists()


def test_the_count_is_said_before_the_runs_are_validated(tmp_path, capsys, monkeypatch):
    def refuse(self):
        raise ConfigError("validate", "stopped here")

    monkeypatch.setattr(spec_module.Campaign, "validate", refuse)
    code = main(["campaign", str(_file(tmp_path, 3)), "--out", str(tmp_path / "out"), "--no-progress"])
    lines = capsys.readouterr().err.splitlines()
    assert code == 2 and len(lines) == 2
    assert lines[0] == "devlearn: campaign many (profile paper): 6 runs = 1 optimizer x 1 schedule x 2 cases x 3 seeds"
    assert lines[1].startswith("devlearn: error: validate: stopped here")


def test_max_runs_lets_a_larger_grid_run_and_refuses_nonsense(tmp_path, capsys):
    f = _file(tmp_path, 3)
    code = main(["campaign", str(f), "--out", str(tmp_path / "out"), "--no-progress", "--max-runs", "5"])
    err = capsys.readouterr().err
    assert code == 2 and "6 runs" in err and "limit of 5" in err and "--max-runs 6" in err
    assert main(["campaign", str(f), "--out", str(tmp_path / "out"), "--no-progress", "--max-runs", "6"]) == 0
    assert "6 runs = " in capsys.readouterr().err
    assert main(["campaign", str(f), "--out", str(tmp_path / "o2"), "--max-runs", "0"]) == 2
    assert "--max-runs: must be an integer >= 1" in capsys.readouterr().err


def test_the_count_includes_every_axis():
    c = parse_campaign({"grid": {
        "oracle": "synthetic", "cases": ["case1", "case2", "case3"], "seeds": [0, 4], "iterations": 1,
        "optimizers": [{"name": "hill-climber"}, {"name": "random-search"}],
        "schedules": [{"name": "gradient"}, {"name": "gradient", "label": "g2"}],
        "curricula": [{"name": "fixed"}]}})
    assert c.n_runs == len(c.runs()) == 2 * 2 * 1 * 3 * 2
    assert c.size_text() == "2 optimizers x 2 schedules x 1 curriculum x 3 cases x 2 seeds"
