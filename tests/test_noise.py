"""Rollout noise (devlearn/oracles/noise.py): keyed by each evaluation's own seed, never by its batch,
off by default (and then nothing is drawn), checked as every option is."""

from __future__ import annotations

import copy
import json
import math
import pickle

import mujoco
import numpy as np
import pytest

from devlearn import registry
from devlearn.errors import ConfigError
from devlearn.joints import models_dir
from devlearn.maturation import MotorSpace, get_case
from devlearn.oracles import noise as noise_module
from devlearn.oracles.noise import NoiseOptions
from devlearn.seeding import ROLLOUT_NOISE, evaluation_seeds, rollout_noise_rng

WALK = np.array(json.loads((models_dir() / "acroban" / "gaits" / "walk.json").read_text())["params"])
ALL = {"init_qpos_noise": 0.03, "init_qvel_noise": 0.2, "friction_scale_noise": 0.2, "mass_scale_noise": 0.2,
       "target_noise": 0.02}
FIELDS = tuple(ALL)


def acroban(**options):
    return registry.oracles.get("acroban")({"threads": 1, "t_end": 1.0, **options})


def rows(records) -> list:
    """Records as comparable tuples (NaN written as None, so that NaN == NaN)."""
    def clean(v):
        return None if isinstance(v, float) and math.isnan(v) else v
    return [(clean(r.fitness), r.outcome, r.sim_time, {k: clean(v) for k, v in r.metrics.items()}) for r in records]


@pytest.fixture(scope="module")
def candidates() -> np.ndarray:
    x = MotorSpace(acroban().layout, get_case("none")).box(0.0).uniform(np.random.default_rng(4), 2)
    return np.vstack([WALK[None], x])


# -- options -------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["acroban", "mjcf"])
def test_the_noise_options_are_part_of_both_mujoco_oracles_and_off_by_default(name, tmp_path):
    from test_mjcf_oracle import write_robot

    options = {"joints": str(write_robot(tmp_path))} if name == "mjcf" else {}
    oracle = registry.oracles.get(name)(options)
    assert all(getattr(oracle.options, f) == 0.0 for f in FIELDS)
    assert not oracle.compiled.noise.on and oracle.options.part(NoiseOptions) == NoiseOptions()


@pytest.mark.parametrize("options, words", [
    ({"mass_scale_noise": 1.0}, ["mass_scale_noise", "[0, 1)"]),
    ({"friction_scale_noise": 1.5}, ["friction_scale_noise", "[0, 1)"]),
    ({"mass_scale_noise": -0.1}, ["mass_scale_noise"]),
    ({"init_qpos_noise": 4.0}, ["init_qpos_noise", "3.14159"]),
    ({"init_qvel_noise": 60.0}, ["init_qvel_noise", "50"]),
    ({"target_noise": "inf"}, ["target_noise"]),
    ({"target_noise": "nan"}, ["target_noise"]),
    ({"init_qpos_noise": "a"}, ["init_qpos_noise", "number"]),
])
def test_bad_noise_values_are_one_line_config_errors(options, words, capsys):
    from devlearn.cli import main

    with pytest.raises(ConfigError) as exc:
        acroban(**options)
    assert "\n" not in str(exc.value) and all(w in str(exc.value) for w in words), str(exc.value)
    args = ["evaluate", "--oracle", "acroban", "--neutral"]
    for k, v in options.items():
        args += ["--oracle-opt", f"{k}={v}"]
    assert main(args) == 2
    line = capsys.readouterr().err.strip()
    assert line and "\n" not in line and "Traceback" not in line and all(w in line for w in words), line


def test_noise_off_never_reads_the_seed(candidates, monkeypatch):
    """Off, a record is today's: no stream is derived and the seeds are never looked at."""
    def refuse(*args):
        raise AssertionError("a noise stream was drawn with the noise off")

    monkeypatch.setattr(noise_module, "rollout_noise_rng", refuse)
    explicit = acroban(**{f: 0.0 for f in FIELDS})
    seeded = explicit.evaluate(candidates, evaluation_seeds(0, 0, len(candidates)))
    assert rows(seeded) == rows(acroban().evaluate(candidates, [None] * len(candidates)))  # type: ignore[list-item]


# -- determinism -----------------------------------------------------------------------------------------------------


def test_the_noise_streams_are_children_of_the_evaluations_key():
    seed = evaluation_seeds(5, 3, 4, run_key=(7,))[2]
    child = np.random.SeedSequence(5, spawn_key=(7, 1, 3, 2, ROLLOUT_NOISE, 4))
    assert np.array_equal(rollout_noise_rng(seed, 4).random(3), np.random.default_rng(child).random(3))
    assert not np.array_equal(rollout_noise_rng(seed, 4).random(3), np.random.default_rng(seed).random(3))


def test_a_noisy_record_depends_on_its_seed_not_on_its_batch_block_threads_or_process(candidates):
    seeds = evaluation_seeds(2, 0, 3)
    together = acroban(**ALL).evaluate(candidates, seeds)
    assert len({r.fitness for r in together}) == 3
    # reversed, on two threads, one row per block
    reordered = acroban(**ALL, threads=2, max_block=1).evaluate(candidates[::-1], seeds[::-1])[::-1]
    assert rows(reordered) == rows(together)
    for i in range(len(candidates)):  # alone, and inside a larger batch of others
        alone = acroban(**ALL).evaluate(candidates[i:i + 1], seeds[i:i + 1])
        assert rows(alone) == rows(together[i:i + 1])
    crowd = np.vstack([candidates, candidates[:1]])
    others = evaluation_seeds(9, 0, 4)
    mixed = acroban(**ALL, max_block=2).evaluate(crowd, [others[0], seeds[1], others[2], seeds[0]])
    assert rows(mixed[1:2]) == rows(together[1:2]) and rows(mixed[3:]) == rows(together[:1])
    shipped = pickle.loads(pickle.dumps(acroban(**ALL)))  # what a worker process receives
    assert rows(shipped.evaluate(candidates, seeds)) == rows(together)


def test_a_noisy_batch_is_the_same_in_any_chunking_of_the_loop(candidates):
    """The loop's chunks (one per worker) carry their rows' seeds; what a worker receives is the
    pickled oracle (the test above)."""
    from devlearn.executors import SerialExecutor
    from devlearn.loop import evaluate_batch

    oracle, seeds = acroban(**ALL), evaluation_seeds(4, 2, 3)
    one = evaluate_batch(oracle, candidates, seeds, SerialExecutor(), chunks=1)
    assert rows(evaluate_batch(oracle, candidates, seeds, SerialExecutor(), chunks=3)) == rows(one)
    assert rows(one) == rows(oracle.evaluate(candidates, seeds))


def test_two_seeds_give_two_rollouts_and_one_seed_one(candidates):
    oracle = acroban(**ALL)
    x = np.repeat(candidates[:1], 3, axis=0)
    a, b, c = oracle.evaluate(x, [evaluation_seeds(0, 0, 2)[0], evaluation_seeds(0, 0, 2)[1], evaluation_seeds(0, 0, 1)[0]])
    assert a.fitness != b.fitness and rows([a]) == rows([c])
    assert all(r.fitness != acroban().evaluate(candidates[:1], [None])[0].fitness for r in (a, b))  # type: ignore[list-item]


@pytest.mark.parametrize("field", FIELDS)
def test_each_kind_of_noise_perturbs_the_rollout_alone(field, candidates):
    base = acroban().evaluate(candidates[:1], [None])[0]  # type: ignore[list-item]
    noisy = acroban(**{field: ALL[field]}).evaluate(candidates[:1], evaluation_seeds(0, 0, 1))[0]
    assert noisy.outcome == base.outcome == "ok" and noisy.fitness != base.fitness


def test_a_kind_turned_on_leaves_the_other_kinds_draws_and_a_scale_scales_them():
    seeds = evaluation_seeds(1, 0, 2)
    alone = acroban(init_qvel_noise=0.2).compiled.noise.start(seeds)
    mixed = acroban(init_qvel_noise=0.2, friction_scale_noise=0.1).compiled.noise.start(seeds)
    doubled = acroban(init_qvel_noise=0.4).compiled.noise.start(seeds)
    assert alone is not None and mixed is not None and doubled is not None
    assert np.array_equal(alone.qvel, mixed.qvel) and "geom_friction" in mixed.model and not alone.model
    noise = acroban().compiled.noise
    dofs = noise.dof_adr
    assert np.allclose(doubled.qvel[:, dofs], 2 * alone.qvel[:, dofs], rtol=0, atol=1e-15)


# -- what each noise perturbs ----------------------------------------------------------------------------------------


def test_the_initial_posture_noise_moves_the_table_joints_and_the_start_is_settled():
    oracle = acroban(init_qpos_noise=0.05, init_qvel_noise=0.3)
    noise, model = oracle.compiled.noise, oracle.model
    start = noise.start(evaluation_seeds(0, 0, 4))
    assert start is not None and start.qpos is not None and start.qvel is not None and not start.model
    q0 = noise.qpos_init
    dq = start.qpos[:, noise.qpos_adr] - q0[noise.qpos_adr]
    assert 0 < np.abs(dq).max() <= 0.05 and np.all(start.qpos[:, noise.qpos_adr] >= noise.low)
    assert np.all(np.abs(start.qvel[:, noise.dof_adr]) <= 0.3) and np.abs(start.qvel[:, noise.dof_adr]).max() > 0
    root = model.jnt_qposadr[model.joint("root").id]
    assert np.array_equal(start.qpos[:, root:root + 2], np.repeat(q0[None, root:root + 2], 4, axis=0))  # x, y
    assert np.array_equal(start.qpos[:, root + 3:root + 7], np.repeat(q0[None, root + 3:root + 7], 4, axis=0))
    assert np.all(start.qpos[:, root + 2] >= q0[root + 2])  # raised out of the floor, never lowered
    trolley = [model.jnt_qposadr[model.joint(n).id] for n in ("trolley_x", "trolley_y", "trolley_yaw")]
    assert np.array_equal(start.qpos[:, trolley], np.repeat(q0[None, trolley], 4, axis=0))
    settle = noise.settle
    arms = settle.passive_qpos
    assert len(arms) == 8 and np.abs(start.qpos[:, arms] - q0[arms]).max() > 1e-3  # the passive arms follow
    for q, v in zip(start.qpos, start.qvel):
        depth, pos, jac = settle._probe(q, mujoco.MjData(model))
        assert depth <= settle.depth0 + 1e-12  # no deeper in the floor than the initial state
        assert np.abs(pos - settle.pos0).max() < 1e-9 and np.abs(jac @ v - settle.vel0).max() < 1e-9  # hands held


def test_settling_keeps_the_hands_on_the_handle_at_the_start(monkeypatch):
    """0.05 rad on the example gait: settled, no hand lets go at the start; not settled, a perturbed
    leg's sole starts in the floor and a perturbed trunk's hands off the handle, and hands let go."""
    seeds = evaluation_seeds(3, 0, 12)
    x = np.repeat(WALK[None], 12, axis=0)

    def early_releases():
        records = acroban(init_qpos_noise=0.05, t_end=0.5).evaluate(x, seeds)
        return sum(1 for r in records if r.metrics["grip_released"] <= 0.2)

    assert early_releases() == 0
    monkeypatch.setattr(noise_module.Settle, "apply", lambda self, qpos, qvel, moved: None)
    assert early_releases() >= 3


def test_friction_noise_is_one_factor_per_rollout_on_every_geom_and_pair():
    noise = acroban(friction_scale_noise=0.3).compiled.noise
    start = noise.start(evaluation_seeds(0, 0, 5))
    assert start is not None and set(start.model) == {"geom_friction", "pair_friction"} and start.qpos is None
    for name in ("geom_friction", "pair_friction"):
        nominal = noise.nominal[name]
        ratio = start.model[name][:, nominal > 0] / nominal[nominal > 0]
        assert np.allclose(ratio, ratio[:, :1]) and np.all(np.abs(ratio - 1) <= 0.3)
    assert len(np.unique(start.model["pair_friction"][:, 0, 0])) == 5


def test_mass_noise_scales_each_robot_body_and_its_inertia_never_the_trolley():
    oracle = acroban(mass_scale_noise=0.2)
    noise, model = oracle.compiled.noise, oracle.model
    start = noise.start(evaluation_seeds(0, 0, 3))
    assert start is not None and set(start.model) == {"body_mass", "body_inertia"} and start.set_const
    mass = noise.nominal["body_mass"]
    robot = np.zeros(model.nbody, dtype=bool)
    robot[noise.bodies] = True
    assert robot[model.body("pelvis").id] and robot[model.body("l_foot").id] and np.all(mass[robot] > 0)
    assert not robot[model.body("trolley").id] and not robot[model.body("l_grip").id] and not robot[0]
    assert np.array_equal(start.model["body_mass"][:, ~robot], np.repeat(mass[None, ~robot], 3, axis=0))
    ratio = start.model["body_mass"] / np.where(robot, mass, 1.0)
    assert np.all(np.abs(ratio[:, robot] - 1) <= 0.2)
    assert len(np.unique(ratio[0, robot])) == robot.sum()  # one factor per body
    assert np.allclose(start.model["body_inertia"][:, robot], noise.nominal["body_inertia"][robot] * ratio[:, robot, None])


def test_mass_noise_derives_the_models_constants_again():
    """A block's simulation equals a lone MjData whose model has that row's masses and mj_setConst."""
    from devlearn.oracles.stepping import start_data

    oracle = acroban(mass_scale_noise=0.3)
    robot = oracle.compiled
    start = robot.noise.start(evaluation_seeds(0, 0, 2))
    assert start is not None
    model = copy.deepcopy(robot.model)  # never the shared model
    data = mujoco.MjData(model)
    start_data(model, data, robot.stepping.keyframe, start, row=1)
    assert not np.array_equal(model.body_subtreemass, robot.model.body_subtreemass)
    assert not np.array_equal(model.dof_invweight0, robot.model.dof_invweight0)
    lone = oracle.evaluate(WALK[None], evaluation_seeds(0, 0, 2)[1:])[0]
    pair = oracle.evaluate(np.repeat(WALK[None], 2, axis=0), evaluation_seeds(0, 0, 2))[1]
    assert rows([lone]) == rows([pair])


def test_target_noise_is_gaussian_per_servo_update_and_drawn_update_by_update():
    noise = acroban(target_noise=0.02).compiled.noise
    seed = evaluation_seeds(0, 0, 1)[0]
    block = noise.targets([seed], 400)
    assert block is not None and block.shape == (1, 400, 17)
    assert 0.018 < block.std() < 0.022 and abs(block.mean()) < 0.002
    rng = noise.target_rng(seed)
    stepwise = np.stack([noise.target_draw(rng, (17,)) for _ in range(400)])  # what the Gymnasium env draws
    assert np.array_equal(stepwise, block[0])


def test_a_diverged_rollout_stays_diverged_under_noise(tmp_path):
    from test_mjcf_oracle import write_robot

    unstable = write_robot(tmp_path, dt=0.02, integrator="Euler", kp=1e6, frc=1e6)
    oracle = registry.oracles.get("mjcf")({"joints": str(unstable), "t_end": 2.0, "threads": 1, **ALL})
    x = MotorSpace(oracle.layout, get_case("none")).box(0.0).uniform(np.random.default_rng(5), 4)
    records = oracle.evaluate(x, evaluation_seeds(0, 0, 4))
    assert any(r.outcome == "diverged" for r in records)
    for r in records:
        if r.outcome == "diverged":
            assert math.isnan(r.fitness)


def test_the_mjx_backend_refuses_noise_in_one_line():
    with pytest.raises(ConfigError) as exc:
        acroban(backend="mjx", target_noise=0.01)
    assert exc.value.field == "oracle option backend='mjx'" and "target_noise" in str(exc.value)
    assert "\n" not in str(exc.value)


# -- where the options are set ---------------------------------------------------------------------------------------


def test_noise_is_set_per_run_from_the_cli_a_campaign_file_and_with_options(tmp_path, capsys):
    from devlearn.campaign.spec import load_campaign
    from devlearn.cli import main
    from devlearn.run import build

    out = tmp_path / "run"
    assert main(["run", "--oracle", "acroban", "--optimizer", "hill-climber", "--optimizer-opt", "initial_samples=4",
                 "--oracle-opt", "init_qpos_noise=0.01", "--oracle-opt", "t_end=0.2", "--iterations", "1",
                 "--out", str(out), "--no-progress", "--workers", "1"]) == 0
    capsys.readouterr()
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["resolved_options"]["oracle"]["init_qpos_noise"] == 0.01

    toml = tmp_path / "noisy.toml"
    toml.write_text('[grid]\noracle = "acroban"\ncases = ["case1"]\nseeds = 1\niterations = 1\n'
                    'oracle_options = { target_noise = 0.01, mass_scale_noise = 0.1 }\n'
                    '[[grid.optimizers]]\nname = "hill-climber"\n')
    oracle = build(load_campaign(toml).runs()[0].config).oracle
    assert oracle.options.target_noise == 0.01 and oracle.options.mass_scale_noise == 0.1
    toml.write_text(toml.read_text().replace("mass_scale_noise = 0.1", "mass_scale_noise = 1.0"))
    with pytest.raises(ConfigError, match="mass_scale_noise"):
        load_campaign(toml).validate()

    quiet = acroban()
    noisy = quiet.with_options({"friction_scale_noise": 0.2})
    assert noisy.options.friction_scale_noise == 0.2 and quiet.options.friction_scale_noise == 0.0
    seed = evaluation_seeds(0, 0, 1)
    assert noisy.evaluate(WALK[None], seed)[0].fitness != quiet.evaluate(WALK[None], seed)[0].fitness
    with pytest.raises(ConfigError, match="friction_scale_noise"):
        quiet.with_options({"friction_scale_noise": -1})


def test_a_replay_is_the_evaluation_of_its_seed():
    oracle = acroban(**ALL)
    record, qpos = oracle.replay(WALK)
    assert rows([record]) == rows(oracle.evaluate(WALK[None], evaluation_seeds(0, 0, 1)))
    other, _ = oracle.replay(WALK, evaluation_seeds(0, 0, 2)[1])
    assert rows([other]) == rows(oracle.evaluate(WALK[None], evaluation_seeds(0, 0, 2)[1:]))
    assert qpos.shape[0] == oracle.compiled.n_steps
