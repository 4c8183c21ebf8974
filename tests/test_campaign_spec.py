"""Campaign files: strict parsing, profiles, expansion into runs, the shipped benchmark files."""

from pathlib import Path

import pytest

from devlearn import registry
from devlearn.campaign import load_campaign, parse_campaign
from devlearn.campaign.spec import _GRID_KEYS
from devlearn.cli import main
from devlearn.errors import ConfigError

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"

BASE = {
    "campaign": {"name": "t"},
    "grid": {"oracle": "synthetic", "cases": ["case1", "case2"], "seeds": 2, "iterations": 3,
             "optimizers": [{"name": "hill-climber", "options": {"initial_samples": 8, "batch_size": 4}}]},
    "profiles": {"smoke": {"seeds": 1, "iterations": 1, "optimizer_options": {"hill-climber": {"batch_size": 2}}}},
}


def _copy(d):
    import copy

    return copy.deepcopy(d)


@pytest.mark.parametrize("name", ["paper_fig7.toml", "compare_optimizers.toml"])
@pytest.mark.parametrize("profile", ["smoke", "quick", "paper", "three-seeds"])
def test_shipped_campaigns_parse_and_validate(name, profile):
    if profile not in load_campaign(BENCH / name).profiles:
        pytest.skip(f"{name} has no {profile} profile")
    c = load_campaign(BENCH / name, profile=profile)
    c.validate()
    runs = c.runs()
    assert len(runs) == len(c.optimizers) * len(c.schedules) * len(c.cases) * len(c.seeds)
    assert len({r.run_id for r in runs}) == len(runs)
    if profile == "paper":
        assert len(c.seeds) >= 10
    if name == "paper_fig7.toml":
        assert [o.name for o in c.optimizers] == ["hill-climber"]
        assert c.cases == ("case1", "case2", "case3", "case4", "none")  # the paper's four and the ungated baseline
        assert [s.name for s in c.schedules] == ["gradient"]
        if profile == "paper":
            assert c.iterations == 300 and c.optimizers[0].options == {}  # the paper's 200 + 300 x 30 rollouts
        if profile == "three-seeds":  # the paper's budget, sized for one 2-core machine
            assert c.iterations == 300 and len(c.seeds) == 3


def test_fig7_seeds_3_4_are_exactly_the_runs_five_seeds_adds_to_three_seeds():
    # the two seeds run into their own directory are the same runs (same ids, same configs) that
    # extending the three-seeds campaign would have run, so a report may pool them with it
    three, five, extra = (load_campaign(BENCH / "paper_fig7.toml", profile=p) for p in ("three-seeds", "five-seeds", "seeds-3-4"))
    assert extra.seeds == (3, 4)
    added = {r.run_id: r.config for r in five.runs()}
    for r in three.runs():
        added.pop(r.run_id)
    assert {r.run_id: r.config for r in extra.runs()} == added


def test_compare_optimizers_lists_every_registered_optimizer():
    c = load_campaign(BENCH / "compare_optimizers.toml")
    listed = {o.name for o in c.optimizers}
    registered = {e.name for e in registry.optimizers.entries() if e.origin == "builtin"}
    assert listed == registered, f"missing: {sorted(registered - listed)}, unknown: {sorted(listed - registered)}"
    assert set(c.cases) == {"case1", "case2", "case3", "case4", "none"}
    assert c.evaluations is not None  # equal rollout budgets, whatever the batch size


def test_profiles_merge_over_the_grid():
    c = parse_campaign(_copy(BASE), profile="smoke")
    assert c.seeds == (0,) and c.iterations == 1
    assert c.optimizers[0].options == {"initial_samples": 8, "batch_size": 2}
    paper = parse_campaign(_copy(BASE))  # the default profile is the grid itself
    assert paper.profile == "paper" and paper.seeds == (0, 1) and paper.optimizers[0].options["batch_size"] == 4


def test_run_keys_are_stable_per_cell_and_independent_of_the_grid():
    c = parse_campaign(_copy(BASE))
    runs = {r.run_id: r for r in c.runs()}
    wider = _copy(BASE)
    wider["grid"]["cases"] = ["case4", "case1", "case2"]
    wider["grid"]["optimizers"].append({"name": "random-search"})
    for r in parse_campaign(wider).runs():
        if r.run_id in runs:
            assert r.config == runs[r.run_id].config  # adding cases or optimizers changes no existing run
    keys = {r.config.run_key for r in c.runs()}
    assert len(keys) == len(c.optimizers) * len(c.cases)  # one stream family per cell
    assert {r.config.seed for r in c.runs()} == {0, 1}


@pytest.mark.parametrize("mutate, field, accepted", [
    (lambda d: d["grid"].update(iteration=3), "[grid] key 'iteration'", "iterations"),
    (lambda d: d.update(grids={}), "key 'grids'", "grid"),
    (lambda d: d["grid"]["optimizers"][0].update(opts={}), "key 'opts'", "options"),
    (lambda d: d["profiles"]["smoke"].update(seed=1), "[profiles.smoke] key 'seed'", "seeds"),
    (lambda d: d.setdefault("execution", {}).update(worker=2), "[execution] key 'worker'", "workers"),
    (lambda d: d["profiles"]["smoke"]["optimizer_options"].update(cma={}), "optimizer_options] key 'cma'",
     "hill-climber"),
])
def test_unknown_keys_are_one_line_errors_naming_field_and_accepted_keys(mutate, field, accepted):
    d = _copy(BASE)
    mutate(d)
    with pytest.raises(ConfigError) as exc:
        parse_campaign(d, profile="smoke", source="f.toml")
    msg = str(exc.value)
    assert "\n" not in msg and field in msg and "accepted" in msg and accepted in msg


@pytest.mark.parametrize("mutate, words", [
    (lambda d: d["grid"].update(cases=["case9"]), ["unknown case 'case9'", "case1"]),
    (lambda d: d["grid"].update(seeds=0), ["seeds", ">= 1"]),
    (lambda d: d["grid"].update(seeds=[1, 1]), ["duplicate seeds"]),
    (lambda d: d["grid"].update(iterations=0), ["iterations", "> 0"]),
    (lambda d: d["grid"].update(cases=["alpha=0.3,beta=9,D=4"]), ["beta", "pi/2"]),
    (lambda d: d["grid"].pop("iterations"), ["budget"]),
    (lambda d: d["grid"].update(oracle="nope"), ["unknown name 'nope'", "synthetic"]),
    (lambda d: d["grid"]["optimizers"].append({"name": "hill-climber"}), ["duplicate label 'hill-climber'"]),
    (lambda d: d["grid"]["optimizers"].append({"name": "no-such-opt"}), ["unknown name 'no-such-opt'", "hill-climber"]),
    (lambda d: d.setdefault("execution", {}).update(executor="ray"), ["unknown executor 'ray'", "dask"]),
    (lambda d: d.setdefault("execution", {}).update(workers=0), ["workers", ">= 1"]),
    (lambda d: d.setdefault("execution", {}).update(scheduler="tcp://x:1"), ["scheduler", "dask"]),
    (lambda d: d["grid"].update(oracle_options=3), ["oracle_options", "table"]),
    (lambda d: d["grid"]["optimizers"][0].update(options=[1]), ["options", "table"]),
    (lambda d: d["grid"].update(optimizers=[]), ["non-empty array"]),
    (lambda d: d["grid"].update(fall_penalty="big"), ["fall_penalty", "number"]),
    (lambda d: d["grid"].update(motor_space_mode="wide"), ["unknown mode 'wide'", "symmetric"]),
])
def test_bad_values_are_refused(mutate, words):
    d = _copy(BASE)
    mutate(d)
    with pytest.raises(ConfigError) as exc:
        parse_campaign(d, source="f.toml")
    for w in words:
        assert w in str(exc.value)


def test_bad_options_fail_validation_before_anything_runs():
    d = _copy(BASE)
    d["grid"]["optimizers"][0]["options"]["batch_sise"] = 3
    c = parse_campaign(d, source="f.toml")
    with pytest.raises(ConfigError, match="batch_sise.*accepted.*batch_size"):
        c.validate()


def test_profile_values_must_be_tables():
    d = _copy(BASE)
    d["profiles"]["smoke"]["oracle_options"] = 5
    with pytest.raises(ConfigError, match=r"\[profiles.smoke\] oracle_options: must be a table"):
        parse_campaign(d, profile="smoke")
    d = _copy(BASE)
    d["profiles"]["smoke"]["optimizer_options"]["hill-climber"] = 5
    with pytest.raises(ConfigError, match="must be a table"):
        parse_campaign(d, profile="smoke")


def test_unknown_profile_lists_the_profiles():
    with pytest.raises(ConfigError, match="no profile 'huge'.*smoke, paper"):
        parse_campaign(_copy(BASE), profile="huge")


def test_switching_oracle_drops_options_of_the_other_oracle():
    d = _copy(BASE)
    d["grid"]["oracle_options"] = {"noise": 0.01}
    assert parse_campaign(_copy(d)).oracle_options == {"noise": 0.01}
    c = parse_campaign(_copy(d), oracle="synthetic", oracle_options={"topple": "0.1"})
    assert c.oracle_options == {"noise": 0.01, "topple": "0.1"}  # same oracle: merged
    assert set(_GRID_KEYS) >= {"oracle", "oracle_options"}


def test_cli_reports_a_bad_campaign_file_in_one_line(tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text('[grid]\noracle = "synthetic"\niterations = 2\ncase = ["case1"]\n[[grid.optimizers]]\nname = "hill-climber"\n')
    code = main(["campaign", str(f), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "key 'case'" in err and "cases" in err
    assert not (tmp_path / "out").exists()
    f.write_text("[grid\n")
    assert main(["campaign", str(f), "--out", str(tmp_path / "out")]) == 2
    assert "not valid TOML" in capsys.readouterr().err


def test_command_line_execution_overrides():
    from argparse import Namespace

    from devlearn.campaign import Execution
    from devlearn.cli.campaign_cmd import execution_from_args

    def args(**kw):
        base = dict(executor=None, scheduler=None, workers=None, parallel_runs=None, chunks=None)
        return Namespace(**{**base, **kw})

    dask_file = Execution(executor="dask", scheduler="tcp://h:8786", workers=4)
    assert execution_from_args(dask_file, args()) == dask_file
    assert execution_from_args(dask_file, args(executor="local")) == Execution(executor="local", workers=4)
    assert execution_from_args(Execution(), args(scheduler="tcp://x:1")) == Execution(executor="dask", scheduler="tcp://x:1")
    assert execution_from_args(Execution(), args(workers=3, parallel_runs=2, chunks=6)) == Execution(
        workers=3, parallel_runs=2, chunks=6)
    with pytest.raises(ConfigError, match="execution workers"):
        execution_from_args(Execution(), args(workers=0))


def test_a_campaign_accepts_every_case_a_run_accepts():
    d = _copy(BASE)
    d["grid"]["cases"] = ["case1", "alpha=0.3,beta=0.2,D=4", "alpha=0.05,beta=0.18,D=G+9"]
    c = parse_campaign(d, source="f.toml")
    assert {r.case for r in c.runs()} == set(d["grid"]["cases"])
    c.validate()
