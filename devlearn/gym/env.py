"""A devlearn MuJoCo robot behind the Gymnasium API: :class:`RobotEnv`.

The env steps the robot the ``acroban`` / ``mjcf`` oracle compiles
(:class:`~devlearn.oracles.rollout.CompiledRobot`: same MJCF, sensors, 4 ms timestep for Acroban,
options) through the oracle's own pieces, one simulation at a time, so that a policy that outputs
the oracle's servo targets (``action_space="joint-range"``) reproduces the oracle's fitness step for
step:

* **the action** is one number per joint of the table. By default (``action_space="normalized"``,
  the convention RL libraries expect) a float32 in [-1, 1] mapped affinely onto the joint's
  interval of the motor space that the maturation clock ``psi`` opens for ``case``: -1 its low
  end, +1 its high end (:meth:`RobotEnv.to_targets`); with ``case="none"`` (default) that is the
  joint's whole range. ``"joint-range"``: the position-servo targets themselves (rad, float64),
  clipped to the same motor space;
* **one env step is one servo update**: the action's servo targets are held for the physics
  steps ``s`` with ``update_of_step[s] == k`` at env step ``k``,
  as the oracle holds each CPG sample. Targets are sent at ``servo_rate`` (100 Hz) in time, so at
  a 4 ms timestep an env step is alternately 3 and 2 physics steps: 10 ms on average
  (``info["time"]`` is exact). The episode has one step per update before ``t_end``;
* the simulation is stepped by :class:`~devlearn.oracles.stepping.LoneBlock`, a block of one row
  advanced one physics step at a time through :func:`~devlearn.oracles.stepping.step_batch`'s own
  hook dispatch, windows and divergence rule (:class:`~devlearn.oracles.stepping.Block`,
  :func:`~devlearn.oracles.stepping.step_data`): there is one stepping core, not a copy of it;
* each attachment's hooks (the trolley's, :meth:`~devlearn.attachments.trolley.hooks.TrolleyRig.hooks`: the wheel drive
  every ``chunk`` physics steps, the grip release every window) and the walk-forward task's monitor
  (:class:`~devlearn.tasks.walk_forward.WalkMonitor`) are the oracle's own instances, called at
  the same physics steps with the same sensors as :func:`~devlearn.oracles.stepping.step_batch`
  calls them;
* the task's failure rule (a walk's fall, :meth:`~devlearn.tasks.walk_forward.WalkMonitor.fails`:
  the CoM below ``fall_fraction`` of its initial height) is checked after every physics step and
  terminates the episode at that step, with the task's score there. The window it fails in is
  then handed to the hooks padded with that step's sensors (steps the oracle masks), so the grips
  and metrics are the oracle's;
* a blow-up (:func:`~devlearn.oracles.stepping.diverged`, or MuJoCo raising) terminates it with
  ``info["status"] == "diverged"``, reward 0, ``info["score"]`` None and the last observation
  before the blow-up: a diverged state is not a state, so nothing of it is passed on as a number;
* an action of the wrong shape, or with NaN or infinity, is refused with one
  :class:`~devlearn.errors.ConfigError` before anything is simulated, so the episode goes on as it
  was: MuJoCo would zero every control and warn rather than simulate it (:meth:`RobotEnv.to_targets`);
* the episode is truncated at ``t_end``. The oracle also simulates ``settle_time`` beyond ``t_end``
  to see a fall in progress (the state at ``t_end`` included); that check belongs to its scoring
  of a whole gait, not to an episode, so an episode matches the oracle run with ``settle_time=0``.

Reward: the task's score gained during the step (:class:`~devlearn.tasks.base.EpisodeMonitor`; a
walk's: the forward progress of the whole-body CoM), so an episode's return is the oracle's fitness
less the score at the start (0 for a walk; ``info["score"]`` holds the fitness exactly). The env
follows the robot's task: ``devlearn/Mjcf-v0`` with a table whose ``[task]`` is ``reach`` is a
reaching episode. Observation (float32,
a finite box: :meth:`RobotEnv._observation_box` gives each bound and why): the table's joint angles
and velocities, the torso IMU (angular velocity and gravity direction in the torso site's frame, or
the root body's without ``[model] torso_site``), the CoM height, and each attachment's part (a
trolley's: its lead ``d - d0`` (m), its wheel command (m/s) and one held flag per grip,
:mod:`devlearn.attachments.trolley.observation`). A value beyond its bound is
clipped to it; random-action and random-gait episodes, falls included, stay well inside (the
fastest joint or torso in 90 episodes of Acroban and a second robot: 11 rad/s, against the bound
of 50). The terminal observation of a fall is of the state at the fall.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from .. import registry
from ..errors import ConfigError
from ..maturation import MotorSpace, get_case
from ..oracles.hooks import DIVERGED, RAN_OUT, Hook
from ..oracles.noise import RolloutNoise
from ..oracles.stepping import LoneBlock, start_data
from ..render import View, view_camera
from ..tasks.base import EpisodeMonitor, TaskScorer
from .offscreen import Offscreen

ACTION_SPACES = ("normalized", "joint-range")
# Observation bounds (module docstring): joint and torso speeds, and the angle margin past a joint's range.
SPEED_LIMIT = 50.0  # rad/s (m/s for a slide joint): ~5x the fastest seen in random and falling episodes
ANGLE_MARGIN = 0.1  # of a joint's range, each side: a soft joint limit lets an impact push a joint past its stop
ENV_OPTIONS = ("render_mode", "width", "height", "action_space", "case", "psi", "motor_space_mode",
               "reset_noise")  # besides the oracle's
RESET_OPTIONS = ("psi", "reset_noise")


def _clock(field: str, value: Any) -> float:
    """``value`` as a float that is finite and >= 0, else one :class:`ConfigError` naming ``field``."""
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    if not (ok and math.isfinite(value) and value >= 0):
        raise ConfigError(field, f"must be a finite number >= 0, got {value!r}", "a finite number >= 0")
    return float(value)


class RobotEnv(gym.Env):
    """A MuJoCo robot of a devlearn oracle (``acroban`` or ``mjcf``) as a Gymnasium environment.

    ``action_space="normalized"`` (default): a float32 ``Box(-1, 1, (J,))`` mapped affinely onto the
    motor space of the maturation ``case`` at the clock ``psi`` (-1 the low end of each joint's
    interval, +1 its high end); ``"joint-range"``: the servo targets themselves (rad), ``Box`` of the
    joint table's ranges, clipped to the same motor space. ``case="none"`` (default) opens every
    joint's whole range at any psi; ``reset(options={"psi": ...})`` moves the clock.
    The oracle's rollout noise options (:mod:`devlearn.oracles.noise`: ``init_qpos_noise``,
    ``init_qvel_noise``, ``friction_scale_noise``, ``mass_scale_noise``, ``target_noise``; 0, off,
    by default) perturb each episode as they perturb a rollout (see :meth:`reset`); ``reset_noise``
    s is the env's older name for ``init_qpos_noise = init_qvel_noise = s``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(self, oracle: str = "acroban", render_mode: str | None = None, width: int = 480,
                 height: int = 360, action_space: str = "normalized", case: str = "none", psi: float = 0.0,
                 motor_space_mode: str = "scaled", reset_noise: float = 0.0, **options: Any):
        if render_mode not in (None, "rgb_array"):
            raise ConfigError("render_mode", f"unknown render mode {render_mode!r}", "None, rgb_array")
        if not isinstance(action_space, str) or action_space not in ACTION_SPACES:
            raise ConfigError("action_space", f"unknown action space {action_space!r}", ACTION_SPACES)
        self.render_mode = render_mode
        try:
            self.oracle = registry.oracles.get(oracle)(options)
        except ConfigError as exc:  # an unknown key: it may be a misspelt option of the env's own
            if exc.problem != "unknown option":
                raise
            raise ConfigError(exc.field, exc.problem, sorted([*str(exc.accepted).split(", "), *ENV_OPTIONS])) from None
        self.robot = robot = self.oracle.compiled  # type: ignore[attr-defined]  # a MujocoOracle
        if not isinstance(robot.task.monitor(1), EpisodeMonitor):
            raise ConfigError(f"oracle {oracle!r} task", f"{type(robot.task).__name__} cannot score an episode "
                              "step by step", "a task whose monitor has fails, score and failed_score")
        self.task: TaskScorer = robot.task
        self.model = copy.deepcopy(robot.model)  # its own: a withdrawal writes model fields, and the compiled robot is shared
        self.data = mujoco.MjData(self.model)
        self.q_init = robot.q_init
        self.timestep = float(self.model.opt.timestep)
        self.end_step = self.task.end_step
        # first physics step of every servo update before t_end, and the end of the last one
        self._bounds = np.r_[np.flatnonzero(np.diff(robot.update_of_step[:self.end_step], prepend=-1)),
                             self.end_step]
        self.n_updates = len(self._bounds) - 1
        self.dt = self.end_step * self.timestep / self.n_updates  # mean env step (s)
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}
        table = self.oracle.table  # type: ignore[attr-defined]
        self._qadr = np.array([self.model.jnt_qposadr[self.model.joint(n).id] for n in table.names])
        self._vadr = np.array([self.model.jnt_dofadr[self.model.joint(n).id] for n in table.names])
        act = robot.servo_actuators[0]
        self._root = int(self.model.body_rootid[self.model.jnt_bodyid[self.model.actuator_trnid[act, 0]]])
        site = dict(table.extra.get("model", {})).get("torso_site")
        self._imu = ((mujoco.mjtObj.mjOBJ_SITE, self.model.site(site).id) if site is not None
                     else (mujoco.mjtObj.mjOBJ_BODY, self._root))
        self.motor_space = MotorSpace(self.oracle.layout, get_case(case), motor_space_mode)  # type: ignore[arg-type]
        self.psi = _clock("psi", psi)
        self.reset_noise = _clock("reset_noise", reset_noise)
        self._noise = self._episode_noise(self.reset_noise, "reset_noise")
        self.noise_seed: np.random.SeedSequence | None = None  # the key of this episode's noise (None: off)
        self._target_rng: np.random.Generator | None = None
        self._open_motor_space()
        self.normalized = action_space == "normalized"
        self.action_space = (gym.spaces.Box(-1.0, 1.0, (len(table),), dtype=np.float32) if self.normalized
                             else gym.spaces.Box(table.low, table.high, dtype=np.float64))
        self.observation_space = self._observation_box()
        self._obs_low = self.observation_space.low.astype(float)  # float32 bounds, so the cast stays inside
        self._obs_high = self.observation_space.high.astype(float)
        self._view = View(width=width, height=height)
        self._renderer: Offscreen | None = None  # created by the first render() that render_mode asks for
        self._camera: Any = None

    def _open_motor_space(self) -> None:
        """Each joint's interval of servo targets at ``self.psi`` (the box the clock opens). An end
        within 1e-12 rad of the table's range is that end to the bit (``n - 1.0 * (n - lo)`` may round
        off it), so a ``joint-range`` action is clipped exactly as the oracle's ranges clip it."""
        table = self.oracle.table  # type: ignore[attr-defined]
        low, high = self.motor_space.joint_intervals(self.psi)
        self._low = np.where(np.abs(low - table.low) <= 1e-12, table.low, low)
        self._high = np.where(np.abs(high - table.high) <= 1e-12, table.high, high)

    def _episode_noise(self, reset_noise: float, field: str) -> RolloutNoise:
        """The oracle's rollout noise, with ``reset_noise`` s > 0 for both its initial-state scales."""
        noise = self.robot.noise
        if not reset_noise > 0:
            return noise
        if noise.options.init_qpos_noise > 0 or noise.options.init_qvel_noise > 0:
            raise ConfigError(field, "is the env's name for init_qpos_noise and init_qvel_noise together",
                              "reset_noise, or the oracle's init_qpos_noise and init_qvel_noise, not both")
        try:
            return noise.with_options(dataclasses.replace(noise.options, init_qpos_noise=reset_noise,
                                                          init_qvel_noise=reset_noise))
        except ConfigError as exc:
            raise ConfigError(field, exc.problem) from None

    # -- episode ----------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """The oracle's initial state (qpos0 or the table's keyframe), perturbed by the rollout noise
        when it is on; the dynamics are deterministic.

        The noise is the oracle's (:mod:`devlearn.oracles.noise`; off by default: the oracle's state
        to the bit, and nothing drawn): an episode is the oracle's rollout under the noise of one key.
        Each reset with noise on draws that key, :attr:`noise_seed` = ``SeedSequence(k)`` with ``k``
        a 63-bit integer from ``self.np_random``, which ``seed`` seeds (Gymnasium's rule: the same
        seed, the same episode; numpy's global RNG is never used). The initial state, friction and
        masses are then drawn from it at the reset, and the servo target noise from it at each step,
        J numbers per step, as the oracle draws them: ``oracle.evaluate(params, [env.noise_seed])``
        is the same rollout. ``reset_noise`` s (the env's older name) sets both initial-state scales:
        each table joint's angle plus a uniform draw in [-s, s] rad (clipped to its range), its
        velocity one in [-s, s] rad/s.

        ``options`` (Gymnasium's convention) may hold ``psi`` (the maturation clock of this episode's
        motor space) and ``reset_noise``. Each stays in force for later resets, so an autoreset (a
        vector env's, which passes no options) keeps it. Options are checked before anything
        changes: a bad one is one :class:`ConfigError` and leaves the env as it was.
        """
        if options is not None:
            if not isinstance(options, dict):
                raise ConfigError("reset options", f"must be a dict, got {type(options).__name__}", RESET_OPTIONS)
            unknown = sorted(set(options) - set(RESET_OPTIONS), key=str)
            if unknown:
                raise ConfigError("reset options", f"unknown keys {unknown}", RESET_OPTIONS)
            psi = _clock("reset option psi", options["psi"]) if "psi" in options else self.psi
            noise = _clock("reset option reset_noise", options["reset_noise"]) if "reset_noise" in options else None
            episode_noise = self._episode_noise(noise, "reset option reset_noise") if noise is not None else None
            if psi != self.psi:
                self.psi = psi
                self._open_motor_space()
            if noise is not None and episode_noise is not None:
                self.reset_noise, self._noise = noise, episode_noise
        super().reset(seed=seed)
        m, d, robot = self.model, self.data, self.robot
        start, self.noise_seed, self._target_rng = None, None, None
        if self._noise.on:
            self.noise_seed = np.random.SeedSequence(int(self.np_random.integers(2**63)))
            start = self._noise.start([self.noise_seed])
            if self._noise.options.target_noise > 0:
                self._target_rng = self._noise.target_rng(self.noise_seed)
        start_data(m, d, robot.stepping.keyframe, start)  # the oracle's start of one row
        monitor = self.task.monitor(1)
        assert isinstance(monitor, EpisodeMonitor)  # checked in __init__
        self.monitor = monitor
        self.rig_hooks = [tuple(rig.hooks(1, self.monitor)) for rig in robot.rigs]
        self.hooks: list[Hook] = [self.monitor, *(h for hooks in self.rig_hooks for h in hooks)]
        bound = {"eq_active": d.eq_active[None, :]}  # a view: a hook switching a grip off writes MjData
        # per-simulation model fields are this env's model's own (each hook sets them in start)
        bound.update({name: getattr(m, name)[None] for hook in self.hooks for name in hook.expands})
        # the simulation, stepped through step_batch's hook dispatch, windows and divergence rule
        self.sim = LoneBlock(robot.stepping, d, robot.servo_actuators, self.hooks, bound, model=m)
        self._score = self.monitor.score(self.sim.latest)  # the score at the start (a walk's: 0)
        self.update = 0  # servo updates (env steps) done
        self._last_obs = self._observation()
        return self._last_obs.copy(), self._info()

    def step(self, action):
        if self.status != RAN_OUT or self.update >= self.n_updates:
            raise RuntimeError("step called on a finished episode: call reset")
        target = self.to_targets(action)  # checked before anything is simulated
        if self._target_rng is not None:  # the servo's error, drawn as the oracle draws it (one update)
            target = target + self._noise.target_draw(self._target_rng, target.shape)
        for _ in range(self._bounds[self.update], self._bounds[self.update + 1]):
            if self.sim.step(target, stop=self._fails) != RAN_OUT:
                break
        self.update += 1
        if self.status == DIVERGED:  # no state to observe and no score: the last observation, reward 0
            reward = 0.0
        else:
            mujoco.mj_forward(self.model, self.data)  # the state after the step, for the observation
            if self.status != RAN_OUT:  # the task's failure: its score there, as the oracle's record
                score = self.monitor.failed_score()
            else:
                score = self.monitor.score(self.data.sensordata)
            reward, self._score = score - self._score, score
            self._last_obs = self._observation()
        terminated = self.status != RAN_OUT
        truncated = not terminated and self.update >= self.n_updates
        return self._last_obs.copy(), float(reward), terminated, truncated, self._info()

    def to_targets(self, action) -> np.ndarray:
        """The servo targets (rad) that ``action`` sends, inside the motor space ``[low, high]`` that
        ``psi`` opens: ``low + (a + 1) / 2 * (high - low)`` for a normalised action ``a`` clipped to
        [-1, 1] (a frozen joint, ``low == high``, holds its neutral angle whatever ``a``); a
        ``joint-range`` action clipped to ``[low, high]``. Clipped, not refused: an RL policy's
        Gaussian samples leave any box.

        An action of another shape, or with NaN or infinity, is refused with one :class:`ConfigError`
        naming the action, before anything is simulated (the episode goes on as it was): MuJoCo would
        not simulate it but zero every control, warn, and let the step report ``ok`` with a reward.
        """
        shape = self.action_space.shape
        if np.iscomplexobj(action):  # float() would drop the imaginary part with only a ComplexWarning
            raise ConfigError("action", f"must be real numbers, got complex values {action!r:.60}",
                              f"an array of shape {shape} of real numbers")
        try:
            a = np.asarray(action, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError("action", f"must be numbers, got {type(action).__name__} {action!r:.60}",
                              f"an array of shape {shape}") from None
        if a.shape != shape:
            raise ConfigError("action", f"has shape {a.shape}",
                              f"shape {shape}: one number per joint of the joint table, in its order")
        bad = ~np.isfinite(a)
        if bad.any():
            names = [self.oracle.table.names[i] for i in np.flatnonzero(bad)]  # type: ignore[attr-defined]
            raise ConfigError("action", f"is not finite ({', '.join(f'{n}={a[i]}' for n, i in zip(names, np.flatnonzero(bad)))})",
                              "finite numbers (values beyond the space's bounds are clipped to them)")
        if self.normalized:
            a = self._low + (np.clip(a, -1.0, 1.0) + 1.0) * 0.5 * (self._high - self._low)
        return np.clip(a, self._low, self._high)

    def action_of(self, targets) -> np.ndarray:
        """The action that sends the servo ``targets`` (rad), clipped to the motor space: the inverse
        of :meth:`to_targets` (a frozen joint's action is 0), in the action space's dtype (float32
        rounds a normalised action to about 1e-7 of a joint's interval)."""
        t = np.clip(np.asarray(targets, dtype=float), self._low, self._high)
        if not self.normalized:
            return t
        width = self._high - self._low
        a = np.divide(2.0 * (t - self._low), width, out=np.ones_like(t), where=width > 0) - 1.0
        return np.clip(a, -1.0, 1.0).astype(np.float32)

    @property
    def steps(self) -> int:
        """Physics steps simulated (and kept) in this episode."""
        return self.sim.steps

    @property
    def status(self) -> str:
        """``"ok"`` while the episode runs or once truncated, ``"fell"`` or ``"diverged"``."""
        return self.sim.end

    def _fails(self, sensors: np.ndarray) -> bool:
        """The task's failure rule at one step's sensors (a walk's fall): the episode stops at that
        step, which the monitor then ends it at."""
        return bool(self.monitor.fails(sensors))

    # -- observation ------------------------------------------------------------------------------
    def _observation_box(self) -> gym.spaces.Box:
        """Finite float32 bounds of every observation, in its order (RL libraries scale by them and
        warn of infinite ones): a joint's angle within its MJCF range (the table's if the joint has
        none) widened by ``ANGLE_MARGIN`` of it each side; joint and torso angular speeds within
        ``SPEED_LIMIT``; the gravity direction within [-1, 1]; the CoM height within [0, 2 x the
        standing height]; each attachment's part within the bounds it gives."""
        m, robot = self.model, self.robot
        table = self.oracle.table  # type: ignore[attr-defined]
        jid = [m.joint(n).id for n in table.names]
        limited = m.jnt_limited[jid].astype(bool)
        lo = np.where(limited, m.jnt_range[jid, 0], table.low)
        hi = np.where(limited, m.jnt_range[jid, 1], table.high)
        pad = ANGLE_MARGIN * (hi - lo)
        n = len(jid) + 3  # joint velocities, torso angular velocity
        # a robot standing on a floor keeps its CoM in [0, 2 x standing]; one in the z = 0 plane (a
        # planar arm) within twice its extent either side
        z = robot.standing_height
        z_lo, z_hi = (0.0, 2.0 * z) if z > 0 else (-2.0 * float(m.stat.extent), 2.0 * float(m.stat.extent))
        low = [lo - pad, np.full(n, -SPEED_LIMIT), np.full(3, -1.0), [z_lo]]
        high = [hi + pad, np.full(n, SPEED_LIMIT), np.full(3, 1.0), [z_hi]]
        for rig in robot.rigs:  # each attachment's part (the trolley's: its lead, wheel command, grips)
            a, b = rig.observation_bounds(float(m.stat.extent), self.end_step * self.timestep)
            low.append(a)
            high.append(b)
        return gym.spaces.Box(np.concatenate(low).astype(np.float32), np.concatenate(high).astype(np.float32),
                              dtype=np.float32)

    def _observation(self) -> np.ndarray:
        """The observation (float32) of the current state, clipped to :meth:`_observation_box`."""
        return np.clip(self._observation_raw(), self._obs_low, self._obs_high).astype(np.float32)

    def _observation_raw(self) -> np.ndarray:
        m, d = self.model, self.data
        objtype, objid = self._imu
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, objtype, objid, vel, 1)  # local frame: [angular, linear]
        rot = (d.site_xmat[objid] if objtype == mujoco.mjtObj.mjOBJ_SITE else d.xmat[objid]).reshape(3, 3)
        gravity = rot.T @ np.array([0.0, 0.0, -1.0])
        parts = [d.qpos[self._qadr], d.qvel[self._vadr], vel[:3], gravity, [d.subtree_com[self._root, 2]]]
        for rig, hooks in zip(self.robot.rigs, self.rig_hooks):
            parts.append(rig.observe(hooks, self.sim.latest, d.ctrl))  # the sensors the hooks read
        obs = np.concatenate([np.asarray(p, dtype=float).ravel() for p in parts])
        return np.where(np.isfinite(obs), obs, 0.0)  # a diverged state is never observed; this is a guard

    def _info(self) -> dict[str, Any]:
        # a diverged episode has no score (the oracle's fitness is NaN): None, not NaN, not the last number
        score = None if self.status == DIVERGED else self._score
        info: dict[str, Any] = {"score": score, "status": self.status, "time": self.steps * self.timestep}
        for rig, hooks in zip(self.robot.rigs, self.rig_hooks):
            info.update(rig.info(hooks))
        return info

    # -- rendering --------------------------------------------------------------------------------
    def render(self):
        """An RGB frame (height, width, 3) with ``render_mode="rgb_array"``, else None.

        No GL is touched until a frame is asked for, and ``MUJOCO_GL`` need not be set: the renderer
        (:class:`~devlearn.gym.offscreen.Offscreen`) picks an offscreen backend itself."""
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            m = self.model
            m.vis.global_.offwidth = max(m.vis.global_.offwidth, self._view.width)
            m.vis.global_.offheight = max(m.vis.global_.offheight, self._view.height)
            self._renderer = Offscreen(m, self._view.width, self._view.height)
            self._camera = view_camera(m, self.data, self._view, self._root, self.robot.standing_height)
        cam, follow = self._camera
        if follow is not None:
            follow()
        return self._renderer.render(self.model, self.data, cam)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
