"""``--backend``: the oracle options it stands for, its refusals, and the lockstep a GPU campaign gets."""

import json

import pytest

from devlearn.cli import main
from devlearn.cli.common import GPU_BLOCK, backend_options
from devlearn.errors import ConfigError


def test_cpu_and_mjx_set_the_oracles_backend_and_leave_the_rest():
    assert backend_options(None, {"t_end": "1"}) == {"t_end": "1"}
    assert backend_options("mjx", {"t_end": "1"}) == {"t_end": "1", "backend": "mjx"}
    assert backend_options("cpu", {"backend": "cpu"}) == {"backend": "cpu"}


def test_a_backend_option_that_disagrees_is_refused():
    with pytest.raises(ConfigError, match="--backend: mjx disagrees with --oracle-opt backend=cpu"):
        backend_options("mjx", {"backend": "cpu"})


def test_gpu_is_mjx_in_blocks_of_thousands_unless_told_otherwise(monkeypatch):
    import devlearn.oracles.mjx as mjx

    monkeypatch.setattr(mjx, "require_gpu", lambda: None)
    assert backend_options("gpu", {}) == {"backend": "mjx", "max_block": str(GPU_BLOCK)}
    assert backend_options("gpu", {"max_block": "2048"})["max_block"] == "2048"


def test_gpu_without_a_gpu_is_one_line(capsys):
    # without JAX: what to install; with JAX on a CPU-only machine: that it finds no GPU
    code = main(["run", "--oracle", "acroban", "--backend", "gpu", "--iterations", "1", "--out", "unused", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "backend" in err
    assert "GPU" in err or "pip install 'devlearn[mjx]'" in err


def test_a_gpu_campaign_gathers_every_run_into_one_block(tmp_path, monkeypatch, capsys):
    import devlearn.campaign as campaign
    import devlearn.oracles.mjx as mjx

    monkeypatch.setattr(mjx, "require_gpu", lambda: None)
    seen = {}

    class Result:
        failed: dict = {}
        reevaluation = None

        def to_json(self):
            return {}

    def fake_run(c, out, execution, **kw):
        seen.update(oracle_options=c.oracle_options, executor=execution.executor, parallel_runs=execution.parallel_runs)
        return Result()

    monkeypatch.setattr(campaign, "run_campaign", fake_run)
    toml = tmp_path / "c.toml"
    toml.write_text('[campaign]\nname = "c"\n[grid]\noracle = "acroban"\ncases = ["case1", "none"]\nseeds = 3\n'
                    'iterations = 2\n[[grid.optimizers]]\nname = "hill-climber"\n[[grid.schedules]]\nname = "gradient"\n')
    code = main(["campaign", str(toml), "--out", str(tmp_path / "out"), "--backend", "gpu"])
    assert code == 0, capsys.readouterr().err
    assert json.loads(capsys.readouterr().out)["campaign"] == "c"
    assert seen == {"oracle_options": {"backend": "mjx", "max_block": str(GPU_BLOCK)}, "executor": "gather",
                    "parallel_runs": 6}
