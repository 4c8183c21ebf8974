"""devlearn.gym: the Gymnasium environments reproduce the oracle step for step and pass Gymnasium's checker."""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import devlearn.gym  # noqa: E402,F401  (registration)
from devlearn.errors import ConfigError  # noqa: E402
from devlearn.gym import CPGPolicy, RobotEnv  # noqa: E402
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
    env = gymnasium.make("devlearn/Acroban-v0", threads=1, action_space="joint-range")
    ret, info, n, terminated = episode(env, WALK)
    record = oracles.get("acroban")({"threads": 1}).evaluate(WALK[None, :], [None])[0]
    assert record.outcome == "ok" and not terminated and n == 900  # 9 s of 10 ms servo periods
    assert abs(ret - record.fitness) < 1e-9 and info["score"] == record.fitness


def test_falls_and_grip_releases_match_the_oracle_to_the_physics_step():
    options = {"threads": 1, "settle_time": 0.0, "t_end": 4.0}
    env = gymnasium.make("devlearn/Acroban-v0", action_space="joint-range", **options)
    oracle = oracles.get("acroban")(options)
    x = MotorSpace(oracle.layout, get_case("none")).box(0.0).uniform(np.random.default_rng(3), 2)
    records = oracle.evaluate(x, [None, None])
    assert [r.outcome for r in records] == ["fell", "fell"]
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
    env = RobotEnv(t_end=0.1, threads=1, action_space="joint-range")
    obs, info = env.reset()
    q0 = env.q_init
    for k in range(10):
        obs, reward, terminated, truncated, info = env.step(q0)
        assert truncated == (k == 9) and not terminated
    with pytest.raises(RuntimeError, match="reset"):
        env.step(q0)


def test_the_env_pickles_like_its_oracle():
    env = RobotEnv(t_end=0.1, threads=1)
    env.reset()
    assert pickle.loads(pickle.dumps(env.oracle)).layout.dim == env.oracle.layout.dim


def test_the_entry_point_is_declared_and_registers_idempotently():
    import importlib.metadata

    eps = {e.name: e.value for e in importlib.metadata.entry_points(group="gymnasium.envs")}
    assert eps.get("devlearn") == "devlearn.gym:register_envs"
    devlearn.gym.register_envs()
    assert set(devlearn.gym.ENV_IDS) <= set(gymnasium.registry)


def test_the_example_script_reproduces_the_oracle():
    env = {**os.environ, "PYTHONPATH": str(ROOT)}  # this checkout's devlearn, whatever is installed
    r = subprocess.run([sys.executable, str(ROOT / "docs" / "examples" / "gym_cpg.py")], capture_output=True,
                       text=True, env=env)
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
    options = {"joints": stickbot(tmp_path, **robot), "t_end": 1.0, "threads": 1, "settle_time": 0.0}
    env = gymnasium.make("devlearn/Mjcf-v0", action_space="joint-range", **options)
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
        assert info["status"] == record.outcome
        if record.outcome != "diverged":
            assert abs(ret - record.fitness) < 1e-9 and info["time"] == record.sim_time
    assert {r.outcome for r in records} == ({"ok", "fell"} if not robot else {"diverged"})


def test_one_env_step_is_one_servo_update_of_3_or_2_physics_steps():
    """At Acroban's 4 ms timestep and 100 Hz servo updates an env step is 3 then 2 physics steps
    (the steps holding one target), 10 ms on average; the episode has one step per update."""
    env = RobotEnv(t_end=0.1, threads=1, action_space="joint-range")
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
    env = RobotEnv(t_end=0.1, threads=1)
    obs, _ = env.reset(seed=0)
    action = np.zeros(17, dtype=np.float32)
    action[3] = bad
    with pytest.raises(ConfigError, match=r"^action: .*not finite.*chest_pitch"):
        env.step(action)
    assert env.steps == 0 and env.update == 0 and env.status == "ok"  # nothing was simulated
    obs, reward, terminated, truncated, info = env.step(np.zeros(17, dtype=np.float32))
    assert info["status"] == "ok" and env.steps == 3 and np.isfinite(reward)


@pytest.mark.parametrize("action_space", ["normalized", "joint-range"])
@pytest.mark.parametrize("bad", [np.zeros(5), np.zeros((17, 1)), np.zeros((1, 17)), 0.0, np.zeros(18)])
def test_a_misshaped_action_names_the_expected_shape(action_space, bad):
    env = RobotEnv(t_end=0.1, threads=1, action_space=action_space)
    env.reset()
    with pytest.raises(ConfigError, match=r"^action: has shape .*; accepted: shape \(17,\)"):
        env.step(bad)
    with pytest.raises(ConfigError, match=r"^action: must be numbers"):
        env.step(["a"] * 17)
    assert env.steps == 0


def test_a_blow_up_from_a_finite_action_ends_the_episode_as_diverged_not_a_number(tmp_path):
    """The stiff Euler stickbot blows up under a constant finite action: terminated, 'diverged', reward
    0, no distance (the oracle's fitness is NaN), and the last observation before the blow-up."""
    env = RobotEnv("mjcf", joints=stickbot(tmp_path, dt=0.02, integrator="Euler", kp=1e6, frc=1e6), t_end=2.0,
                  threads=1, settle_time=0.0)
    obs, _ = env.reset(seed=0)
    action = np.array([1.0, -1.0, 1.0, 1.0], dtype=np.float32)
    for _ in range(env.n_updates):
        last = obs
        obs, reward, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    assert terminated and not truncated and info["status"] == "diverged"
    assert reward == 0.0 and info["score"] is None
    assert env.observation_space.contains(obs) and np.array_equal(obs, last) and obs is not last
    with pytest.raises(RuntimeError, match="reset"):
        env.step(action)


def test_the_default_action_space_is_normalised_float32_onto_the_motor_space():
    """-1 sends each joint's low, +1 its high, 0 the middle of the motor space psi opens."""
    env = gymnasium.make("devlearn/Acroban-v0", t_end=0.1, threads=1)
    base = env.unwrapped
    space = env.action_space
    assert space.dtype == np.float32 and space.shape == (17,)
    assert np.all(space.low == -1) and np.all(space.high == 1)
    table = base.oracle.table
    env.reset(seed=0)
    servos = base.robot.servo_actuators
    for a, expected in ((-1.0, table.low), (1.0, table.high), (0.0, (table.low + table.high) / 2), (7.0, table.high)):
        env.step(np.full(17, a, dtype=np.float32))
        assert np.allclose(base.data.ctrl[servos], expected, rtol=0, atol=1e-12)
    assert np.allclose(base.action_of(table.neutral), 2 * (table.neutral - table.low) / (table.high - table.low) - 1)


@pytest.mark.parametrize("mode", ["scaled", "symmetric"])
def test_a_gated_case_maps_the_normalised_action_onto_the_box_psi_opens(mode):
    env = RobotEnv(t_end=0.1, threads=1, case="case1", psi=0.0, motor_space_mode=mode)
    space = MotorSpace(env.oracle.layout, get_case("case1"), mode)
    servos = env.robot.servo_actuators
    for psi in (None, 6.0, 2.0):
        env.reset(seed=0, options=None if psi is None else {"psi": psi})
        lo, hi = space.joint_intervals(0.0 if psi is None else psi)
        env.step(-np.ones(17, dtype=np.float32))
        assert np.allclose(env.data.ctrl[servos], lo, rtol=0, atol=1e-12)
        env.step(np.ones(17, dtype=np.float32))
        assert np.allclose(env.data.ctrl[servos], hi, rtol=0, atol=1e-12)
    frozen = lo == hi
    assert frozen.any() and np.all(lo[frozen] == env.oracle.table.neutral[frozen])  # psi 2: knees, ankles frozen
    env.reset()  # psi stays where the last reset's options set it (a vector env's autoreset keeps it)
    assert env.psi == 2.0


def test_the_joint_range_action_space_is_the_servo_targets_clipped_to_the_motor_space():
    env = RobotEnv(t_end=0.1, threads=1, action_space="joint-range")
    table = env.oracle.table
    assert env.action_space.dtype == np.float64
    assert np.array_equal(env.action_space.low, table.low) and np.array_equal(env.action_space.high, table.high)
    env.reset()
    target = np.clip(np.linspace(-3, 3, 17), table.low, table.high)
    env.step(np.linspace(-3, 3, 17))
    assert np.array_equal(env.data.ctrl[env.robot.servo_actuators], target)
    assert np.array_equal(env.action_of(target), target)
    gated = RobotEnv(t_end=0.1, threads=1, action_space="joint-range", case="case1")
    gated.reset()
    gated.step(table.high)
    lo, hi = MotorSpace(gated.oracle.layout, get_case("case1")).joint_intervals(0.0)
    assert np.allclose(gated.data.ctrl[gated.robot.servo_actuators], hi, rtol=0, atol=1e-12)


def test_the_cpg_policy_speaks_the_normalised_space_to_float32_precision():
    env = RobotEnv(t_end=0.1, threads=1)
    policy = CPGPolicy(env, WALK)
    action = policy(None, 0.05)
    assert action.dtype == np.float32 and env.action_space.contains(action)
    assert np.allclose(env.to_targets(action), policy.targets[int(round(0.05 / env.timestep))], rtol=0, atol=1e-6)


@pytest.mark.parametrize("kwargs, field, accepted", [
    ({"action_space": "joint-rnage"}, "action_space", "normalized, joint-range"),
    ({"action_space": None}, "action_space", "normalized, joint-range"),
    ({"case": "case9"}, "case", "case1"),
    ({"motor_space_mode": "wide"}, "motor_space_mode", "scaled, symmetric"),
    ({"psi": -1.0}, "psi", "a finite number >= 0"),
    ({"psi": float("nan")}, "psi", "a finite number >= 0"),
    ({"psi": "1"}, "psi", "a finite number >= 0"),
    ({"reset_noise": -0.1}, "reset_noise", "a finite number >= 0"),
    ({"reset_noise": float("inf")}, "reset_noise", "a finite number >= 0"),
    ({"render_mode": "rgb"}, "render_mode", "None, rgb_array"),
    ({"action_spac": "normalized"}, "oracle 'acroban' option 'action_spac'", "action_space"),
])
def test_the_envs_own_options_are_checked(kwargs, field, accepted):
    with pytest.raises(ConfigError) as err, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # make's own warning of an undeclared render mode
        gymnasium.make("devlearn/Acroban-v0", t_end=0.1, threads=1, **kwargs)
    assert err.value.field == field and accepted in err.value.accepted


# -- observation ---------------------------------------------------------------------------------------------------


def test_the_observation_box_is_finite_float32_and_clips_what_lies_outside():
    env = RobotEnv(t_end=0.1, threads=1)
    space = env.observation_space
    assert space.dtype == np.float32 and np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))
    J, m = 17, env.model
    jid = [m.joint(n).id for n in env.oracle.table.names]
    width = m.jnt_range[jid, 1] - m.jnt_range[jid, 0]
    assert np.allclose(space.low[:J], m.jnt_range[jid, 0] - 0.1 * width, atol=1e-6)
    assert np.all(space.high[J:2 * J + 3] == 50.0) and np.all(space.low[J:2 * J + 3] == -50.0)
    assert np.all(space.high[2 * J + 3:2 * J + 6] == 1.0) and space.low[2 * J + 6] == 0.0
    assert np.isclose(space.high[2 * J + 6], 2 * env.robot.standing_height)
    assert np.isclose(space.high[2 * J + 8], env.robot.attachment("trolley").drive.max_speed)
    assert np.all(space.low[-2:] == 0.0) and np.all(space.high[-2:] == 1.0)
    obs, _ = env.reset()
    assert obs.dtype == np.float32 and space.contains(obs)
    env.data.qvel[env._vadr[0]] = 1e3  # a joint faster than the bound is clipped to it
    assert env._observation()[J] == np.float32(50.0)


def test_random_and_falling_episodes_stay_inside_the_observation_box_unclipped(rng):
    """The bounds are wide: uniform random actions and random gaits, falls included, never reach them."""
    env = RobotEnv(t_end=3.0, threads=1)
    raw = []
    env._observation_raw = lambda: raw.append(RobotEnv._observation_raw(env)) or raw[-1]  # type: ignore[method-assign]
    box = MotorSpace(env.oracle.layout, get_case("none")).box(0.0)
    for k in range(6):
        env.reset(seed=k)
        policy = CPGPolicy(env, box.uniform(rng, 1)[0]) if k % 2 else None
        info = {"time": 0.0}
        while True:
            action = policy(None, info["time"]) if policy else env.action_space.sample()
            _, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
    raw_obs = np.array(raw)
    low, high = env.observation_space.low.astype(float), env.observation_space.high.astype(float)
    assert np.all(raw_obs >= low) and np.all(raw_obs <= high)
    J = 17
    free = np.r_[0:2 * J + 3, 2 * J + 6, 2 * J + 7]  # not the gravity direction, wheel command and held flags
    assert np.all(raw_obs[:, free] > low[free]) and np.all(raw_obs[:, free] < high[free])
    assert np.abs(raw_obs[:, J:2 * J + 3]).max() < 50.0 / 3  # three times the fastest joint or torso seen


# -- reset ---------------------------------------------------------------------------------------------------------


def test_reset_noise_is_off_by_default_and_seeded_by_resets_seed():
    env = RobotEnv(t_end=0.1, threads=1)
    assert np.array_equal(env.reset(seed=0)[0], env.reset(seed=1)[0])  # deterministic without noise
    q0 = env.data.qpos[env._qadr].copy()
    noisy = RobotEnv(t_end=0.1, threads=1, reset_noise=0.02)
    np.random.seed(7)
    state = np.random.get_state()[1].copy()
    a, b, c = noisy.reset(seed=0)[0], noisy.reset(seed=0)[0], noisy.reset(seed=1)[0]
    assert np.array_equal(np.random.get_state()[1], state)  # the global numpy RNG is not used
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    noisy.reset(seed=3)
    dq = noisy.data.qpos[noisy._qadr] - q0
    assert 0 < np.abs(dq).max() <= 0.02 and np.abs(noisy.data.qvel[noisy._vadr]).max() <= 0.02 + 1e-12
    env.reset(seed=0, options={"reset_noise": 0.02})  # the option sets it for this and later resets
    assert env.reset_noise == 0.02 and np.array_equal(env.reset(seed=3)[0], noisy.reset(seed=3)[0])
    env.reset(seed=0, options={"reset_noise": 0.0})
    assert np.array_equal(env.data.qpos[env._qadr], q0)


def test_an_episode_under_rollout_noise_is_the_oracles_rollout_of_its_noise_seed():
    """Every kind of the oracle's noise on: the env draws the oracle's numbers, from the key each reset
    draws from np_random, and scores the oracle's fitness to the bit."""
    options = {"threads": 1, "t_end": 1.0, "settle_time": 0.0, "init_qpos_noise": 0.03, "init_qvel_noise": 0.1,
               "friction_scale_noise": 0.2, "mass_scale_noise": 0.2, "target_noise": 0.02}
    env = RobotEnv(action_space="joint-range", **options)
    oracle = oracles.get("acroban")(options)
    ret, info, _, _ = episode(env, WALK)
    first = env.noise_seed
    record = oracle.evaluate(WALK[None, :], [first])[0]
    assert info["status"] == record.outcome == "ok" and info["score"] == record.fitness
    assert abs(ret - record.fitness) < 1e-9 and info["grip_released"] is None
    assert episode(env, WALK)[1]["score"] == info["score"] and env.noise_seed.entropy == first.entropy  # seed=0 again
    env.reset(seed=1)
    assert env.noise_seed.entropy != first.entropy


def test_without_noise_a_reset_draws_nothing_and_reset_noise_names_both_initial_state_scales():
    env = RobotEnv(t_end=0.1, threads=1)
    env.reset(seed=0)
    assert env.noise_seed is None and env.np_random.random() == np.random.default_rng(0).random()
    noisy = RobotEnv(t_end=0.1, threads=1, reset_noise=0.02)
    assert noisy._noise.options.init_qpos_noise == noisy._noise.options.init_qvel_noise == 0.02
    noisy.reset(seed=0)
    assert noisy.noise_seed is not None
    with pytest.raises(ConfigError) as err:
        RobotEnv(t_end=0.1, threads=1, reset_noise=0.02, init_qpos_noise=0.01)
    assert err.value.field == "reset_noise" and "init_qpos_noise" in str(err.value)
    with pytest.raises(ConfigError) as err:
        env.reset(options={"reset_noise": 4.0})  # beyond pi rad: not a perturbation
    assert err.value.field == "reset option reset_noise" and env.reset_noise == 0.0 and not env._noise.on


@pytest.mark.parametrize("options, field", [({"noise": 0.1}, "reset options"), ({"psi": -1}, "reset option psi"),
                                            ({"reset_noise": "a"}, "reset option reset_noise"),
                                            (["psi"], "reset options")])
def test_reset_options_are_checked(options, field):
    env = RobotEnv(t_end=0.1, threads=1)
    env.reset()
    env.step(np.zeros(17, dtype=np.float32))
    with pytest.raises(ConfigError) as err:
        env.reset(options=options)
    assert err.value.field == field
    assert env.psi == 0.0 and env.reset_noise == 0.0 and env.steps == 3  # a refused reset changed nothing


# -- Gymnasium's checker, make, docs -------------------------------------------------------------------------------


CHECK = """
import warnings
import gymnasium
from gymnasium.utils.env_checker import check_env
import devlearn.gym
from devlearn.errors import DevlearnError

for kwargs in ({{}}, {{"action_space": "joint-range"}}, {{"reset_noise": 0.01, "case": "case4"}}):
    env = gymnasium.make("devlearn/Acroban-v0", t_end=0.3, threads=1, **kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            check_env(env.unwrapped, skip_render_check={skip})
        except DevlearnError as exc:  # no offscreen GL on this machine
            print("NO-GL", exc)
            raise SystemExit(0)
    assert env.unwrapped._renderer is None, "a renderer was created without render_mode"
    messages = [str(w.message) for w in caught]
    if kwargs.get("action_space") == "joint-range":  # the one warning the joint-range space earns
        assert messages and all("symmetric and normalized" in m for m in messages), messages
    else:
        assert not messages, messages
print("OK")
"""


@pytest.mark.parametrize("skip", [True, False], ids=["no-render-check", "render-check"])
def test_gymnasiums_check_env_passes_without_mujoco_gl_and_warns_of_nothing(monkeypatch, skip):
    """Without MUJOCO_GL the env renders only when render_mode asks; the renderer then picks an
    offscreen backend itself (EGL, else OSMesa), as Gymnasium's MuJoCo envs do."""
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.delenv("PYOPENGL_PLATFORM", raising=False)
    monkeypatch.setenv("PYTHONPATH", str(ROOT))
    r = subprocess.run([sys.executable, "-c", CHECK.format(skip=skip)], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    if "NO-GL" in r.stdout:
        assert not skip, r.stdout
        pytest.skip(f"no offscreen OpenGL: {r.stdout.strip()}")
    assert r.stdout.strip().endswith("OK"), r.stdout + r.stderr


def test_make_with_the_module_in_the_id_needs_no_prior_import(monkeypatch):
    code = ("import sys, gymnasium\n"
            "assert not any(m == 'devlearn' or m.startswith('devlearn.') for m in sys.modules)\n"
            "env = gymnasium.make('devlearn.gym:devlearn/Acroban-v0', t_end=0.1, threads=1)\n"
            "obs, info = env.reset(seed=0)\n"
            "assert env.observation_space.contains(obs) and env.spec.id == 'devlearn/Acroban-v0'\n"
            "import devlearn; print(devlearn.__file__)\n")
    monkeypatch.setenv("PYTHONPATH", str(ROOT))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert Path(r.stdout.strip()).resolve() == ROOT / "devlearn" / "__init__.py"


def test_the_docs_install_from_the_checkout_not_an_index():
    """devlearn is not published: `pip install "devlearn[gym]"` would fetch nothing, or someone else's package."""
    for path in (ROOT / "docs" / "gymnasium.md", ROOT / "devlearn" / "gym" / "__init__.py"):
        text = path.read_text()
        assert "devlearn[gym]" not in text, path
    assert 'pip install ".[gym]"' in (ROOT / "docs" / "gymnasium.md").read_text()
