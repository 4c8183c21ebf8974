"""A devlearn MuJoCo robot behind the Gymnasium API: :class:`WalkEnv`.

The env steps the model the ``acroban`` / ``mjcf`` oracle compiles
(:func:`devlearn.oracles.mjcf_build.compile_robot`: same MJCF, sensors, timestep and options) with
the oracle's own rules, so that a policy that outputs the oracle's servo targets reproduces the
oracle's fitness step for step:

* **one env step is one servo period** (``hold`` physics steps, ``1/servo_rate``): the action is
  the position-servo targets of the table's joints (rad), held for that period, as the oracle
  holds each CPG sample;
* the trolley's wheel command (:class:`~devlearn.oracles.trolley.TrolleyController`) is updated
  every ``chunk`` physics steps from the sensors of the last step, as the oracle's rollout does;
* the hands let go of the handle by the oracle's rule (``devlearn.oracles.rollout._release_grips``),
  checked once per window of physics steps, as in the rollout;
* the fall rule terminates the episode at the physics step the CoM drops below ``fall_fraction``
  of its initial height; a blow-up (MuJoCo's bad-state warnings, or non-finite sensors) terminates
  it too, with ``info["status"] == "diverged"`` and no reward;
* the episode is truncated at ``t_end``. The oracle also watches ``settle_time`` beyond ``t_end``
  for a fall in progress; that check belongs to its scoring of a whole gait, not to an episode.

Reward: the forward (x) progress of the whole-body CoM during the step, so an episode's return is
the distance the oracle calls fitness (``info["distance"]`` holds it exactly). Observation (float64):
the table's joint angles and velocities, the torso IMU (angular velocity and gravity direction in
the torso site's frame, or the root body's without ``[model] torso_site``), the CoM height, and with
a trolley its lead ``d - d0`` (m), its wheel command (m/s) and one held flag per grip.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from .. import registry
from ..oracles.rollout import _DIVERGENCE_WARNINGS, _release_grips
from ..oracles.trolley import TrolleyController
from ..render import View, _camera


class WalkEnv(gym.Env):
    """A MuJoCo robot of a devlearn oracle (``acroban`` or ``mjcf``) as a Gymnasium environment."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(self, oracle: str = "acroban", render_mode: str | None = None, width: int = 480,
                 height: int = 360, **options: Any):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.oracle = registry.oracles.get(oracle)(options)
        compiled = self.oracle.compiled
        self.plan = plan = compiled.plan
        self.model = plan.model
        self.data = mujoco.MjData(self.model)
        self.hold = compiled.hold  # physics steps per env step
        self.q_init = compiled.q_init
        dt = self.model.opt.timestep
        self.dt = float(dt) * self.hold
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}
        self.window = plan.chunk * max(1, int(round(plan.window / (plan.chunk * dt))))
        self.end_step = plan.n_steps if plan.end_step is None else plan.end_step
        table = self.oracle.table
        self._qadr = np.array([self.model.jnt_qposadr[self.model.joint(n).id] for n in table.names])
        self._vadr = np.array([self.model.jnt_dofadr[self.model.joint(n).id] for n in table.names])
        root = self.model.body_rootid[self.model.jnt_bodyid[self.model.actuator_trnid[plan.servo_actuators[0], 0]]]
        self._root = int(root)
        site = dict(table.extra.get("model", {})).get("torso_site")
        self._imu = ((mujoco.mjtObj.mjOBJ_SITE, self.model.site(site).id) if site is not None
                     else (mujoco.mjtObj.mjOBJ_BODY, self._root))
        self._trolley = plan.trolley is not None and plan.trolley_actuator is not None
        n_grips = len(plan.probes.grips)
        self.action_space = gym.spaces.Box(table.low, table.high, dtype=np.float64)
        n_obs = 2 * len(table) + 7 + ((2 + n_grips) if self._trolley else 0)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n_obs,), dtype=np.float64)
        self._view = View(width=width, height=height)
        self._renderer = None
        self._camera = None

    # -- episode ----------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """The oracle's initial state (qpos0 or the table's keyframe); the dynamics are deterministic."""
        super().reset(seed=seed)
        m, d, pr = self.model, self.data, self.plan.probes
        if self.plan.keyframe >= 0:
            mujoco.mj_resetDataKeyframe(m, d, self.plan.keyframe)
        else:
            mujoco.mj_resetData(m, d)
        mujoco.mj_forward(m, d)
        self._last = d.sensordata.copy()  # the sensors the trolley reads, as the rollout's records
        self.com0 = self._last[pr.com:pr.com + 3].copy()
        self.z_fall = self.plan.fall_fraction * self.com0[2]
        self._com_x = float(self.com0[0])
        self.steps = 0  # physics steps simulated
        self.status = "ok"
        self._window: list[np.ndarray] = []
        self.released_at = np.full((1, len(pr.grips)), np.nan)
        self._support = np.zeros(1)
        self._warnings = self._warning_count()
        self.trolley = None
        if self._trolley:
            self.trolley = TrolleyController(self.plan.trolley)
            self.trolley.reset(self._last[None, pr.front], self._last[None, pr.follow])
        return self._observation(), self._info()

    def step(self, action):
        if self.status != "ok" or self.steps >= self.end_step:
            raise RuntimeError("step called on a finished episode: call reset")
        m, d, plan, pr = self.model, self.data, self.plan, self.plan.probes
        d.ctrl[plan.servo_actuators] = np.clip(np.asarray(action, dtype=float), self.action_space.low,
                                               self.action_space.high)
        for _ in range(min(self.hold, self.end_step - self.steps)):
            if self.trolley is not None and self.steps % plan.chunk == 0:
                d.ctrl[plan.trolley_actuator] = self.trolley.command(
                    self._last[None, pr.front], self._last[None, pr.follow])[0]
            try:
                mujoco.mj_step(m, d)
            except Exception:  # noqa: BLE001 - MuJoCo raised: the simulation is over
                self.status = "diverged"
                break
            sd = d.sensordata.copy()  # sensors of the state at time steps * dt
            if self._warning_count() > self._warnings or not np.all(np.isfinite(sd)):
                self.status = "diverged"
                break
            self._last = sd
            self.steps += 1
            if sd[pr.com + 2] < self.z_fall:
                self.status = "fell"
                break
            self._window.append(sd)
            if self.steps % self.window == 0:
                self._check_grips()
        if self.status == "ok":
            mujoco.mj_forward(m, d)  # the state after the step, for the observation
            com_x = float(d.sensordata[pr.com])
            if self.steps >= self.end_step and d.sensordata[pr.com + 2] < self.z_fall:
                self.status = "fell"  # fallen exactly at t_end
        elif self.status == "fell":
            com_x = float(self._last[pr.com])
        if self.status == "diverged":
            reward = 0.0
        else:
            reward, self._com_x = com_x - self._com_x, com_x
        terminated = self.status != "ok"
        truncated = not terminated and self.steps >= self.end_step
        return self._observation(), float(reward), terminated, truncated, self._info()

    def _check_grips(self) -> None:
        if self.plan.grip_equalities:
            rec = np.array(self._window)[None]
            valid = np.ones(rec.shape[:2], dtype=bool)
            _release_grips(self.plan, self.data.eq_active[None, :], self.released_at, self._support,
                           np.zeros(1, dtype=int), rec, valid, self.steps * self.model.opt.timestep)
        self._window = []

    def _warning_count(self) -> int:
        return int(sum(self.data.warning[w].number for w in _DIVERGENCE_WARNINGS))

    # -- observation ------------------------------------------------------------------------------
    def _observation(self) -> np.ndarray:
        m, d, pr = self.model, self.data, self.plan.probes
        objtype, objid = self._imu
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, objtype, objid, vel, 1)  # local frame: [angular, linear]
        rot = (d.site_xmat[objid] if objtype == mujoco.mjtObj.mjOBJ_SITE else d.xmat[objid]).reshape(3, 3)
        gravity = rot.T @ np.array([0.0, 0.0, -1.0])
        parts = [d.qpos[self._qadr], d.qvel[self._vadr], vel[:3], gravity, [d.subtree_com[self._root, 2]]]
        if self.trolley is not None:
            sd = self._last
            d0 = self.trolley.d0
            assert d0 is not None  # set by reset
            lead = TrolleyController.distance(sd[pr.front], sd[pr.follow]) - float(d0[0])
            held = np.isnan(self.released_at[0]).astype(float)
            parts += [[lead, d.ctrl[self.plan.trolley_actuator]], held]
        obs = np.concatenate([np.asarray(p, dtype=float).ravel() for p in parts])
        return np.where(np.isfinite(obs), obs, 0.0)

    def _info(self) -> dict[str, Any]:
        return {"distance": self._com_x - float(self.com0[0]), "status": self.status,
                "time": self.steps * float(self.model.opt.timestep),
                # None while every hand holds (not NaN: equal infos must compare equal)
                "grip_released": float(np.nanmin(self.released_at)) if np.isfinite(self.released_at).any()
                else None}

    # -- rendering --------------------------------------------------------------------------------
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            m = self.model
            m.vis.global_.offwidth = max(m.vis.global_.offwidth, self._view.width)
            m.vis.global_.offheight = max(m.vis.global_.offheight, self._view.height)
            self._renderer = mujoco.Renderer(m, self._view.height, self._view.width)
            self._camera = _camera(m, self.data, self._view, self._root)
        cam, follow = self._camera
        if follow is not None:
            follow()
        self._renderer.update_scene(self.data, cam)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
