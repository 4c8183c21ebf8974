"""The device program: a block of rollouts stepped in lockstep by MJX, feedback computed on the device.

One compiled function per robot and batch size (``jax.jit`` of ``jax.vmap`` over worlds): a
``lax.scan`` over the control chunks (``Stepping.chunk`` physics steps, the CPU oracle's), each a
``lax.scan`` of ``mjx.step``. Nothing returns to the host until the block ends: the host would
otherwise be a synchronisation point every 20 ms of simulated time. Rules, each the CPU oracle's:

* **servos**: the servo actuators' ``ctrl`` is the target of the physics step
  (:meth:`~devlearn.oracles.mujoco_oracle.MujocoOracle.targets`), read from a table the program
  holds per world: the dense targets the host sent, or those the program computed from the
  primitive's parameters (:mod:`.targets`); every other control is 0 unless the trolley drives it;
* **the trolley's drive** (:mod:`devlearn.attachments.trolley.controller`): before every chunk,
  ``clip(k (d0 - d) + pull Vtarget, -max_speed, max_speed)`` from the latest sensors;
* **the grips** (:class:`~devlearn.attachments.trolley.hooks.GripRelease`): after every window,
  a hand lets go for good (its equalities' ``eq_active`` set to 0 in that world's data) when its
  force exceeded ``grip_strength`` at a valid step, or when the smoothed support the handle bore
  exceeds ``support_limit``; the steps counted are those up to a fall and before ``t_end``;
* **masks**: a world that fell in a window (the walk's rule: the CoM below ``fall_fraction`` of
  its initial height) or diverged stops at the window's end: its state is frozen and its
  sensors repeat, as the CPU oracle stops stepping it. Divergence is MuJoCo's warning rule: a
  position, velocity or acceleration not finite or beyond ``mjMAXVAL`` (1e10); that step's sensors
  are NaN, so the host's divergence rule (:func:`~devlearn.oracles.stepping.diverged`) sees it.

* **the withdrawal** (:class:`~devlearn.attachments.trolley.hooks.TrolleyWithdrawal`): at the first
  chunk of the scored steps at which ``withdraw_time`` has passed or the CoM has moved
  ``withdraw_distance`` forward (from the latest sensors), ``"release"`` lets both hands go for good
  and ``"unpowered"`` zeroes the drive's gain and bias in that world's copy of the model from that
  chunk on (the model is shared by every world until then: the where that picks a world's values
  costs a few array selections per step), so the wheels give exactly 0 N as on the CPU;
* **a stopped world's solver**: its tolerance is infinite, so its Newton loop ends at once and the
  batch's loop runs only as long as the slowest running world needs.

Either the program scores the worlds itself (:mod:`.scoring`: a few numbers per world come back)
or the host reads every step's sensors (:class:`DeviceOutput`) and scores them with the robot's
own hooks (:mod:`.replay`), the reference. The grips' decision is taken on the device in its
precision and again on the host from the recorded sensors; the two agree unless a force sits
within round-off of a limit (:attr:`DeviceOutput.released_step` lets a caller check).

Attachments other than the trolley, and rollout noise (:mod:`devlearn.oracles.noise`), are
refused, one ConfigError line each.

This module is the second home of those rules (``docs/architecture.md``): a change to one of them
on the CPU is made here too; ``tests/test_mjx_backend.py`` keeps the two equal (the constants
without JAX, the records with it).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import ConfigError
from ..rollout import CompiledRobot
from .scoring import DeviceScore, Reductions, supported
from .targets import Curve, hold_index, servo_table

MAX_VAL = 1e10  # mjMAXVAL: MuJoCo's bound on a sane position, velocity or acceleration
SOLVER_OPTIONS = ("iterations", "ls_iterations", "tolerance", "ls_tolerance")  # mjOption fields a program may override


@dataclass(frozen=True)
class DeviceOutput:
    """What a block produced on the device, on the host as numpy arrays."""

    sensors0: np.ndarray  # (n, nsensordata) at t = 0, after the reset's forward
    sensors: np.ndarray  # (n, n_steps, nsensordata) after every physics step (frozen after a stop)
    final: np.ndarray  # (n, nsensordata) of the final state (forward), for the worlds that ran out
    released_step: np.ndarray  # (n, n_grips) step after which each hand let go on the device (-1: never)


@dataclass(frozen=True)
class _Trolley:
    """The trolley's constants the device program reads (from the compiled rig)."""

    actuator: int
    front: int
    follow: int
    grips: tuple[int, ...]
    grip_equalities: tuple[tuple[int, ...], ...]
    gain: float
    speed: float  # pull * Vtarget
    max_speed: float
    strength: float
    support_limit: float
    support_tau: float
    robot_weight: float
    last_step: int
    absent: bool
    withdraw: str  # "none", "release" or "unpowered"
    due_step: int  # first step at which the withdrawal is due by time (beyond the rollout: never)
    distance: float  # m of forward CoM travel at which it is due (inf: never)
    com: int  # sensordata address of the CoM (x first)


def _trolley(robot: CompiledRobot) -> _Trolley | None:
    """The trolley of ``robot`` as device constants; ConfigError for what the device cannot run."""
    unknown = [r.name for r in robot.rigs if r.name != "trolley"]
    if unknown:
        raise ConfigError("oracle option backend='mjx'", f"cannot run the attachments {unknown} yet", "trolley")
    rig: Any = robot.attachment("trolley")
    if rig is None:
        return None
    w = rig.withdrawal
    d = rig.drive
    due = w.time_step(rig.timestep)
    return _Trolley(rig.actuator, rig.front, rig.follow, tuple(rig.grips), tuple(rig.grip_equalities),
                    float(d.gain), float(d.pull * d.speed), float(d.max_speed), float(rig.release.strength),
                    float(rig.release.support_limit), float(rig.release.support_tau), float(rig.robot_weight),
                    int(rig.last_step), w.mode == "absent", w.withdraw,
                    int(due) if math.isfinite(due) else int(rig.last_step) + 1, float(w.distance), int(rig.com))


def _fall(robot: CompiledRobot) -> tuple[int, float] | None:
    """(sensordata address of the CoM, fall fraction) when the task is a walk, else None: the
    device then stops a world only when it diverges (the host still ends it by the task's rule)."""
    probes = getattr(robot.task, "probes", None)
    fraction = getattr(robot.task, "fall_fraction", None)
    if probes is None or fraction is None:
        return None
    return int(probes.com), float(fraction)


def check_supported(robot: CompiledRobot, scoring: str = "auto") -> None:
    """Raise one ConfigError line if the device cannot run ``robot`` (rollout noise, an attachment
    other than the trolley, ``scoring="device"`` for a robot without the port) or JAX and MJX are
    missing, before any rollout is asked for."""
    from . import require

    why = supported(robot)
    if scoring == "device" and why is not None:
        raise ConfigError("oracle option mjx_scoring='device'", f"cannot score this robot on the device: {why}",
                          "'auto' or 'trace'")

    if robot.noise.on:  # the lockstep program has no per-world model values, states or target draws
        on = ", ".join(robot.noise.options.active)
        raise ConfigError("oracle option backend='mjx'", f"does not run rollout noise ({on} > 0)",
                          "every noise option 0, or backend='cpu'")
    require()
    _trolley(robot)


class DeviceProgram:
    """The compiled lockstep rollout of one robot (see the module docstring).

    Built once per process and robot (compiling the model for MJX and tracing the program cost
    seconds); :meth:`run` compiles once per batch size, so callers pad to a few sizes. ``impl`` is
    MJX's implementation (``"jax"``; ``"warp"`` runs MuJoCo Warp's kernels under the same program
    where a mujoco-warp matching mujoco is installed). ``solver`` overrides the model's solver
    settings for this program only (:data:`SOLVER_OPTIONS`: Newton's ``iterations``, the line
    search's ``ls_iterations``, their tolerances): a batch on a device pays for the slowest world's
    iterations, where the CPU oracle pays for each world's own."""

    def __init__(self, robot: CompiledRobot, impl: str = "jax", solver: Mapping[str, float] | None = None):
        import jax
        import mujoco
        from mujoco import mjx

        self.robot = robot
        self.trolley = _trolley(robot)
        self.fall = _fall(robot)
        st = robot.stepping
        m = robot.model
        if solver:
            m = copy.copy(m)  # the robot's model is shared by the CPU oracle of this process
            for name, value in solver.items():
                if name not in SOLVER_OPTIONS:
                    raise ConfigError("solver", f"unknown option {name!r}", SOLVER_OPTIONS)
                setattr(m.opt, name, type(getattr(m.opt, name))(value))
        self.solver = {name: getattr(m.opt, name) for name in SOLVER_OPTIONS}
        self.n_steps, self.chunk, self.window = st.n_steps, st.chunk, st.window
        self.n_chunks = -(-st.n_steps // st.chunk)
        self.nsd = int(m.nsensordata)
        self.mx = mjx.put_model(m, impl=impl)
        data = mujoco.MjData(m)
        if st.keyframe >= 0:
            mujoco.mj_resetDataKeyframe(m, data, st.keyframe)
        eq0 = np.array(m.eq_active0, dtype=bool)
        if self.trolley is not None and self.trolley.absent:  # the hands never hold
            for eqs in self.trolley.grip_equalities:
                eq0[list(eqs)] = False
        dx = mjx.make_data(self.mx)
        dx = dx.replace(qpos=jax.numpy.asarray(data.qpos, dtype=dx.qpos.dtype),
                        qvel=jax.numpy.asarray(data.qvel, dtype=dx.qvel.dtype),
                        act=jax.numpy.asarray(data.act, dtype=dx.act.dtype),
                        eq_active=jax.numpy.asarray(eq0, dtype=dx.eq_active.dtype))
        self.data0 = jax.jit(mjx.forward)(self.mx, dx)
        self.dtype = self.data0.qpos.dtype
        steps = np.arange(self.n_chunks * self.chunk)
        self._dense_index = np.minimum(steps, self.n_steps - 1).astype(np.int32).reshape(self.n_chunks, self.chunk)
        self._hold_index = hold_index(robot.update_of_step, self.n_chunks, self.chunk)
        self.scorable = supported(robot) is None  # the walk and the trolley: scored on the device if asked
        self._programs: dict[tuple, Any] = {}  # (targets' source, scored on the device) -> jitted program

    def _program(self, key: tuple, make_table: Any, scored: bool) -> Any:
        """The jitted program of the targets' source ``key``; ``make_table()`` gives the function
        from a world's input to its table of targets, asked for only when the program is built."""
        import jax

        run = self._programs.get((key, scored))
        if run is None:
            if scored and not self.scorable:
                raise ConfigError("oracle option mjx_scoring='device'",
                                  f"cannot score this robot on the device: {supported(self.robot)}", "'auto' or 'trace'")

            table_of = make_table()

            def world(mx: Any, d: Any, src: Any, index: Any) -> Any:
                return self._world(mx, d, table_of(src), index, scored)

            run = self._programs[key, scored] = jax.jit(jax.vmap(world, in_axes=(None, None, 0, None)))
        return run

    def launch(self, targets: np.ndarray, scored: bool = False) -> Any:
        """Start the rollouts of ``targets`` (n, n_steps, J) on the device and return its arrays
        without waiting for them (what :meth:`fetch` copies; a timing waits on them alone).
        ``scored``: the program scores the worlds itself (:mod:`.scoring`) and returns no trace."""
        t = np.asarray(targets, dtype=self.dtype)
        return self._program(("dense",), lambda: lambda table: table, scored)(self.mx, self.data0, t, self._dense_index)

    def launch_params(self, params: np.ndarray, curve: tuple[Curve, tuple], scored: bool = False) -> Any:
        """:meth:`launch` for the parameters (n, P) of a primitive whose curve ``curve`` (from
        :func:`~.targets.device_curve`) the program computes itself (:mod:`.targets`)."""
        fn, key = curve
        run = self._program(key, lambda: servo_table(self.robot, fn, self.dtype), scored)
        return run(self.mx, self.data0, np.asarray(params, dtype=self.dtype), self._hold_index)

    def fetch(self, arrays: Any) -> DeviceOutput | DeviceScore:
        """The host's copy of what :meth:`launch` or :meth:`launch_params` started: the trace, or
        the device's scores when the program scored the worlds."""
        import jax

        got = jax.device_get(arrays)
        if isinstance(got, dict):
            return DeviceScore(
                sensors0=np.asarray(got["s0"]), final=np.asarray(got["final"]), end=np.asarray(got["end"]),
                steps=np.asarray(got["steps"]), acc=np.asarray(got["acc"]), head0=np.asarray(got["head0"]),
                at_fall=np.asarray(got["at_fall"]),
                fall_step=np.asarray(got["fall_step"]), at_end=np.asarray(got["at_end"]),
                grip_sums=np.asarray(got["grip"]), support=np.asarray(got["support"]),
                released_step=np.asarray(got["released"]), free_step=np.asarray(got["free_step"]),
                x_free=np.asarray(got["x_free"]), withdrawn=np.asarray(got["withdrawn"]))
        s0, sens, final, released = got
        n = s0.shape[0]
        return DeviceOutput(np.asarray(s0), np.asarray(sens).reshape(n, -1, self.nsd)[:, :self.n_steps],
                            np.asarray(final), np.asarray(released))

    def run(self, targets: np.ndarray, scored: bool = False) -> Any:
        """Roll out ``targets`` (n, n_steps, J) servo angles, every world in lockstep."""
        return self.fetch(self.launch(targets, scored))

    def run_params(self, params: np.ndarray, curve: tuple[Curve, tuple], scored: bool = False) -> Any:
        """Roll out the primitive parameters ``params`` (n, P), their targets computed on the device."""
        return self.fetch(self.launch_params(params, curve, scored))

    @property
    def compilations(self) -> int:
        """The programs compiled so far (one per block size, targets' source and scoring): what a
        warm-up must bound."""
        return sum(int(f._cache_size()) for f in self._programs.values())

    # -- the program of one world, traced under vmap ----------------------------------------------
    def _world(self, mx: Any, d: Any, table: Any, index: Any, scored: bool = False) -> Any:
        """One world's rollout: physics step ``s`` of chunk ``ci`` holds the servo targets
        ``table[index[ci, s]]`` (table (n_rows, J): a dense rollout's every step, or a curve's
        every servo update) -> (sensors at t = 0, sensors (n_chunks, chunk, nsd), final sensors,
        release step of each hand); ``scored``: a dict of the device's scores instead (no trace)."""
        import jax
        import jax.numpy as jnp
        from jax import lax
        from mujoco import mjx

        tr, fall, dt = self.trolley, self.fall, float(self.robot.model.opt.timestep)
        servo = jnp.asarray(self.robot.servo_actuators)
        n_grips = len(tr.grips) if tr is not None else 0
        s_init = d.sensordata
        d0 = s_init[tr.front] - s_init[tr.follow] if tr is not None else 0.0
        z_fall = fall[1] * s_init[fall[0] + 2] if fall is not None else -jnp.inf
        zero = jnp.zeros((), self.dtype)
        carry0 = {
            "d": d, "latest": s_init, "alive": jnp.array(True), "bad": jnp.array(False),
            "fell": jnp.array(False),  # below the fall height at a step of the current window
            "over": jnp.zeros(n_grips, bool), "sum_up": zero, "sum_w": zero, "win_steps": jnp.array(0),
            "support": zero,
            "released": jnp.full(n_grips, -1 if tr is None or not tr.absent else 0),
            "withdrawn": jnp.array(False), "unpowered": jnp.array(False),
        }
        x0 = s_init[tr.com] if tr is not None else 0.0
        red = Reductions(self.robot, self.dtype) if scored else None
        grips_scored = tuple(tr.grips) if tr is not None and not tr.absent else ()  # GripRelease.window sums none when absent
        if red is not None:
            carry0["sc"] = red.init(s_init)
            if tr is not None and tr.absent:  # TrolleyWithdrawal.start: free from the first step
                carry0["sc"] = Reductions.free(carry0["sc"], jnp.array(True), 0, x0)
        if tr is not None and tr.withdraw == "unpowered":
            gain_off = mx.actuator_gainprm.at[tr.actuator].set(0.0)  # kv (ctrl - v) with kv = 0: no force,
            bias_off = mx.actuator_biasprm.at[tr.actuator].set(0.0)  # no implicit damping (hooks.TrolleyWithdrawal)

        def model(c: dict, active: Any) -> Any:
            """The model this world steps: its drive switched off once it is unpowered, and its
            solver's tolerance infinite once it has stopped, so that its Newton loop ends at once
            (under vmap the loop runs until the slowest world converges: a frozen world, whose step
            is discarded, no longer counts)."""
            m = mx
            if tr is not None and tr.withdraw == "unpowered":
                m = m.replace(actuator_gainprm=jnp.where(c["unpowered"], gain_off, mx.actuator_gainprm),
                              actuator_biasprm=jnp.where(c["unpowered"], bias_off, mx.actuator_biasprm))
            return m.replace(opt=m.opt.replace(tolerance=jnp.where(active, m.opt.tolerance, jnp.inf)))

        def sane(x: Any) -> Any:
            return jnp.all(jnp.isfinite(x) & (jnp.abs(x) < MAX_VAL))

        def step(c: dict, xs: tuple[Any, Any]) -> tuple[dict, Any]:
            s, row = xs
            target = table[row]
            d = c["d"]
            active = c["alive"] & (s < self.n_steps)
            ctrl = d.ctrl.at[servo].set(target)
            d1 = mjx.step(model(c, active), d.replace(ctrl=ctrl))
            ok = sane(d1.qpos) & sane(d1.qvel) & sane(d1.qacc)
            keep = active & ok
            d = jax.tree_util.tree_map(lambda new, old: jnp.where(keep, new, old), d1, d.replace(ctrl=ctrl))
            sens = jnp.where(keep, d1.sensordata, jnp.where(active, jnp.nan, c["latest"]))
            c = dict(c, d=d, latest=jnp.where(keep, d1.sensordata, c["latest"]), bad=c["bad"] | (active & ~ok))
            fell_before = c["fell"]
            if fall is not None:
                valid = active & ~fell_before  # the steps a hook counts: up to and with the fall's
                below = active & (sens[fall[0] + 2] < z_fall)
                c["fell"] = fell_before | below
            else:
                valid, below = active, jnp.array(False)
            if red is not None:
                last = tr.last_step if tr is not None else self.n_steps
                c["sc"] = red.step(c["sc"], s, sens, valid, below & ~fell_before,
                                   active & ~fell_before & (s == red.end_step), grips_scored, valid & (s < last))
            c["win_steps"] = c["win_steps"] + (s < self.n_steps)
            if tr is not None and n_grips:
                scored = valid & ~c["bad"] & (s < tr.last_step)
                force = jnp.stack([jnp.linalg.norm(sens[a:a + 3]) for a in tr.grips])
                c["over"] = c["over"] | (scored & (force > tr.strength))
                up = jnp.stack([sens[a + 2] for a in tr.grips]).sum() / tr.robot_weight
                c["sum_up"] = c["sum_up"] + jnp.where(scored, up, 0.0)
                c["sum_w"] = c["sum_w"] + scored
            return c, sens

        def grips(c: dict, s_end: Any) -> dict:
            """The grips' rule at a window's end (GripRelease.window)."""
            assert tr is not None
            alpha = 1.0 - jnp.exp(-c["win_steps"] * dt / tr.support_tau)
            mean_up = c["sum_up"] / jnp.maximum(c["sum_w"], 1.0)
            support = jnp.where(c["alive"], c["support"] + alpha * (mean_up - c["support"]), c["support"])
            carried = support > tr.support_limit
            new = (c["over"] | carried) & (c["released"] < 0) & c["alive"] & ~c["bad"]
            eq = c["d"].eq_active
            for g, eqs in enumerate(tr.grip_equalities):
                for e in eqs:
                    eq = eq.at[e].set(jnp.where(new[g], False, eq[e]))
            return dict(c, d=c["d"].replace(eq_active=eq), support=support,
                        released=jnp.where(new, s_end, c["released"]))

        def withdrawal(c: dict, s: Any) -> dict:
            """The withdrawal's rule at the chunk starting at step ``s`` (TrolleyWithdrawal.control)."""
            assert tr is not None
            moved = c["latest"][tr.com] - x0
            due = c["alive"] & ~c["withdrawn"] & (s < tr.last_step) & ((s >= tr.due_step) | (moved >= tr.distance))
            c = dict(c, withdrawn=c["withdrawn"] | due)
            if red is not None:  # TrolleyWithdrawal.control: free from this chunk, at the latest CoM x
                c["sc"] = Reductions.free(c["sc"], due, s, c["latest"][tr.com])
            if tr.withdraw == "unpowered":
                return dict(c, unpowered=c["unpowered"] | due)
            eq = c["d"].eq_active
            for eqs in tr.grip_equalities:
                for e in eqs:
                    eq = eq.at[e].set(jnp.where(due, False, eq[e]))
            released = jnp.where(due & (c["released"] < 0), s, c["released"])
            return dict(c, d=c["d"].replace(eq_active=eq), released=released)

        def chunk(c: dict, xs: tuple[Any, Any]) -> tuple[dict, Any]:
            ci, rows = xs
            if tr is not None and tr.withdraw != "none":
                c = withdrawal(c, ci * self.chunk)
            d = c["d"]
            if tr is not None:
                latest = c["latest"]
                v = tr.gain * (d0 - (latest[tr.front] - latest[tr.follow])) + tr.speed
                v = 0.0 if tr.absent else jnp.clip(v, -tr.max_speed, tr.max_speed)
                c = dict(c, d=d.replace(ctrl=d.ctrl.at[tr.actuator].set(v)))
            steps = ci * self.chunk + jnp.arange(self.chunk)
            c, sens = lax.scan(step, c, (steps, rows))
            s_end = jnp.minimum((ci + 1) * self.chunk, self.n_steps)
            at_end = (s_end % self.window == 0) | (s_end == self.n_steps)
            ended = grips(c, s_end) if n_grips else c
            if red is not None:
                s0 = s_end - jnp.where(s_end % self.window == 0, self.window, s_end % self.window)
                sc = red.window(ended["sc"], c["alive"], c["bad"], s0)
                if tr is not None and n_grips:  # TrolleyWithdrawal.window: free once every hand has let go
                    sc = Reductions.free(sc, c["alive"] & jnp.all(ended["released"] >= 0), s_end, sens[-1][tr.com])
                ended = dict(ended, sc=sc)
            stop = c["fell"] | c["bad"]
            ended = dict(ended, alive=c["alive"] & ~stop, fell=jnp.array(False), over=jnp.zeros(n_grips, bool),
                         sum_up=zero, sum_w=zero, win_steps=jnp.array(0))
            c = jax.tree_util.tree_map(lambda e, o: jnp.where(at_end, e, o), ended, c)
            return c, (None if red is not None else sens)  # scored on the device: no trace kept

        c, sens = lax.scan(chunk, carry0, (jnp.arange(self.n_chunks), index))
        final = mjx.forward(mx, c["d"]).sensordata
        if red is not None:
            return {"s0": s_init, "final": final, "released": c["released"], "support": c["support"],
                    "withdrawn": c["withdrawn"], **Reductions.output(c["sc"])}
        return s_init, sens, final, c["released"]


def bucket(n: int, smallest: int = 8, largest: int | None = None) -> int:
    """The batch size a block of ``n`` rollouts is padded to: the next of a fixed ladder of sizes,
    the powers of two from ``smallest`` and the sizes half-way between them in ratio (``3 * 2**k``:
    8, 12, 16, 24, 32, 48, ...), and ``largest`` itself (the oracle's ``max_block``; a block is
    never larger). A run whose batch sizes vary then compiles a few programs, not one per size; a
    block pads by a third at most, not by up to a half of its worlds (10,000 rollouts step as
    12,288, not 16,384; the 1,500 of a Fig. 7 iteration in lockstep as 1,536, not 2,048); and a
    block of ``largest`` rows is not padded."""
    if largest is not None and n > largest:
        raise ValueError(f"a block of {n} rows is larger than the largest block size {largest}")
    size = max(smallest, 1 << max(0, math.ceil(math.log2(max(n, 1)))))
    if size >= 2 * smallest and 3 * size // 4 >= n:
        size = 3 * size // 4
    return min(size, largest) if largest is not None else size
