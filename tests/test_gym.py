"""devlearn.gym: the Gymnasium environments reproduce the oracle step for step and pass Gymnasium's checker."""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import devlearn.gym  # noqa: E402,F401  (registration)
from devlearn.errors import ConfigError  # noqa: E402
from devlearn.gym import CPGPolicy, WalkEnv  # noqa: E402
from devlearn.joints import models_dir  # noqa: E402
from devlearn.maturation import MotorSpace, get_case  # noqa: E402
from devlearn.registry import oracles  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
WALK = np.array(json.loads((models_dir() / "acroban" / "gaits" / "walk.json").read_text())["params"])


def episode(env, params):
    policy = CPGPolicy(env, params)
    obs, info = env.reset(seed=0)
    ret, n = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs, info["time"]))
        assert env.observation_space.contains(obs)
        ret, n = ret + reward, n + 1
        if terminated or truncated:
            return ret, info, n, terminated


def test_the_cpg_policy_reproduces_the_oracle_fitness_of_the_example_gait():
    env = gymnasium.make("devlearn/Acroban-v0", threads=1)
    ret, info, n, terminated = episode(env, WALK)
    record = oracles.get("acroban")({"threads": 1}).evaluate(WALK[None, :], [None])[0]
    assert record.status.value == "ok" and not terminated and n == 900  # 9 s of 10 ms servo periods
    assert abs(ret - record.fitness) < 1e-9 and info["distance"] == record.fitness


def test_falls_and_grip_releases_match_the_oracle_to_the_physics_step():
    options = {"threads": 1, "settle_time": 0.0, "t_end": 4.0}
    env = gymnasium.make("devlearn/Acroban-v0", **options)
    oracle = oracles.get("acroban")(options)
    x = MotorSpace(oracle.layout, get_case("none")).box(0.0).uniform(np.random.default_rng(3), 2)
    records = oracle.evaluate(x, [None, None])
    assert [r.status.value for r in records] == ["fell", "fell"]
    for row, record in zip(x, records):
        ret, info, _, terminated = episode(env, row)
        assert terminated and info["status"] == "fell" and info["time"] == record.sim_time
        assert abs(ret - record.fitness) < 1e-9
        assert info["grip_released"] == record.metrics["grip_released"]


def test_gymnasiums_env_checker_passes_for_both_ids():
    from gymnasium.utils.env_checker import check_env

    check_env(gymnasium.make("devlearn/Acroban-v0", t_end=0.3, threads=1).unwrapped, skip_render_check=True)
    env = gymnasium.make("devlearn/Mjcf-v0", joints=str(models_dir() / "acroban" / "joints.toml"), t_end=0.3)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.action_space.shape == (17,) and env.observation_space.shape == (2 * 17 + 7 + 4,)


def test_an_episode_is_truncated_at_t_end_and_then_refuses_steps():
    env = WalkEnv(t_end=0.1, threads=1)
    obs, info = env.reset()
    q0 = env.q_init
    for k in range(10):
        obs, reward, terminated, truncated, info = env.step(q0)
        assert truncated == (k == 9) and not terminated
    with pytest.raises(RuntimeError, match="reset"):
        env.step(q0)


def test_the_env_pickles_like_its_oracle():
    env = WalkEnv(t_end=0.1, threads=1)
    env.reset()
    assert pickle.loads(pickle.dumps(env.oracle)).layout.dim == env.oracle.layout.dim


def test_the_entry_point_is_declared_and_registers_idempotently():
    import importlib.metadata

    eps = {e.name: e.value for e in importlib.metadata.entry_points(group="gymnasium.envs")}
    assert eps.get("devlearn") == "devlearn.gym:register_envs"
    devlearn.gym.register_envs()
    assert set(devlearn.gym.ENV_IDS) <= set(gymnasium.registry)


def test_the_example_script_reproduces_the_oracle():
    r = subprocess.run([sys.executable, str(ROOT / "docs" / "examples" / "gym_cpg.py")], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "|difference|" in r.stdout


def test_rgb_array_frames():
    code = ("import gymnasium, devlearn.gym; env = gymnasium.make('devlearn/Acroban-v0', t_end=0.1, threads=1, "
            "render_mode='rgb_array', width=64, height=48); env.reset(); f = env.render(); "
            "assert f.shape == (48, 64, 3) and f.dtype.name == 'uint8' and f.std() > 0; env.close()")
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    if r.returncode != 0 and "GL" in r.stderr and "AssertionError" not in r.stderr:
        pytest.skip(f"no offscreen OpenGL: {r.stderr.strip().splitlines()[-1]}")
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("robot", [{}, {"dt": 0.02, "integrator": "Euler", "kp": 1e6, "frc": 1e6}])
def test_a_second_robot_without_trolley_matches_its_oracle(tmp_path, robot):
    """The stickbot of tests/test_mjcf_oracle.py (no trolley, no torso site): standing, falling, diverging."""
    sys.path.insert(0, str(ROOT / "tests"))
    try:
        from test_mjcf_oracle import write_robot
    finally:
        sys.path.pop(0)
    options = {"joints": str(write_robot(tmp_path, **robot)), "t_end": 1.0, "threads": 1, "settle_time": 0.0}
    env = gymnasium.make("devlearn/Mjcf-v0", **options)
    oracle = oracles.get("mjcf")(options)
    layout = oracle.layout
    folded = layout.reshape(layout.neutral().copy())
    folded[2:, 1:8] = 1.2 if not robot else np.array([0.5, 0.0, 0.5, 0.0, 0.5, 0.0, 0.5])
    if robot:
        folded[:2, 1:8] = np.array([0.5, -0.5, 0.5, -0.5, 0.5, -0.5, 0.5])
    x = np.stack([layout.neutral(), folded.reshape(-1)])
    records = oracle.evaluate(x, [None, None])
    for row, record in zip(x, records):
        ret, info, _, _ = episode(env, row)
        assert info["status"] == record.status.value
        if record.status.value != "diverged":
            assert abs(ret - record.fitness) < 1e-9 and info["time"] == record.sim_time
    assert {r.status.value for r in records} == ({"ok", "fell"} if not robot else {"diverged"})


def test_one_env_step_is_one_servo_update_of_3_or_2_physics_steps():
    """At Acroban's 4 ms timestep and 100 Hz servo updates an env step is 3 then 2 physics steps
    (the steps holding one target), 10 ms on average; the episode has one step per update."""
    env = WalkEnv(t_end=0.1, threads=1)
    env.reset()
    robot = env.robot
    assert env.timestep == 0.004 and env.n_updates == 10 and abs(env.dt - 0.01) < 1e-12
    sizes = []
    for _ in range(env.n_updates):
        s0 = env.steps
        env.step(env.q_init)
        sizes.append(env.steps - s0)
        assert set(robot.update_of_step[s0:env.steps]) == {env.update - 1}
    assert sizes == [3, 2] * 5 and env.steps == env.end_step == 25


# -- actions: shape, finiteness, the normalised space -------------------------------------------------------------


def stickbot(tmp_path, **robot):
    """The two-legged stickbot of tests/test_mjcf_oracle.py (no trolley): its joint table's path."""
    sys.path.insert(0, str(ROOT / "tests"))
    try:
        from test_mjcf_oracle import write_robot
    finally:
        sys.path.pop(0)
    return str(write_robot(tmp_path, **robot))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_action_is_refused_and_the_episode_goes_on(bad):
    """MuJoCo would zero every control and warn, and the step would report 'ok' with a reward."""
    env = WalkEnv(t_end=0.1, threads=1)
    obs, _ = env.reset(seed=0)
    action = env.q_init.copy()
    action[3] = bad
    with pytest.raises(ConfigError, match=r"^action: .*not finite.*chest_pitch"):
        env.step(action)
    assert env.steps == 0 and env.update == 0 and env.status == "ok"  # nothing was simulated
    obs, reward, terminated, truncated, info = env.step(env.q_init)
    assert info["status"] == "ok" and env.steps == 3 and np.isfinite(reward)


@pytest.mark.parametrize("bad", [np.zeros(5), np.zeros((17, 1)), np.zeros((1, 17)), 0.0, np.zeros(18)])
def test_a_misshaped_action_names_the_expected_shape(bad):
    env = WalkEnv(t_end=0.1, threads=1)
    env.reset()
    with pytest.raises(ConfigError, match=r"^action: has shape .*; accepted: shape \(17,\)"):
        env.step(bad)
    with pytest.raises(ConfigError, match=r"^action: must be numbers"):
        env.step(["a"] * 17)
    assert env.steps == 0


def test_a_blow_up_from_a_finite_action_ends_the_episode_as_diverged_not_a_number(tmp_path):
    """The stiff Euler stickbot blows up under a constant finite action: terminated, 'diverged', reward
    0, no distance (the oracle's fitness is NaN), and the last observation before the blow-up."""
    env = WalkEnv("mjcf", joints=stickbot(tmp_path, dt=0.02, integrator="Euler", kp=1e6, frc=1e6), t_end=2.0,
                  threads=1, settle_time=0.0)
    obs, _ = env.reset(seed=0)
    action = env.action_space.high * np.array([1.0, -1.0, 1.0, 1.0])
    for _ in range(env.n_updates):
        last = obs
        obs, reward, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    assert terminated and not truncated and info["status"] == "diverged"
    assert reward == 0.0 and info["distance"] is None
    assert env.observation_space.contains(obs) and np.array_equal(obs, last) and obs is not last
    with pytest.raises(RuntimeError, match="reset"):
        env.step(action)

