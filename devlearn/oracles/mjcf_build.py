"""Compile a robot for the MuJoCo oracles: load and check its MJCF, then let its parts bind.

:func:`compile_robot` reads the MJCF named by a joint table with ``mujoco.MjSpec`` and checks that
every joint of the table exists and is driven by exactly one position servo whose range does not
clip the table's. It then asks the table's task (:mod:`devlearn.tasks`) and attachments
(:mod:`devlearn.attachments`) to add the sensors they read -- so that a user's model needs no
devlearn-specific element -- sets MJX's contact numerics where the options ask, compiles,
disables MuJoCo's auto-reset so that a blow-up can never pass for a valid state, and binds the
task and the attachments to the compiled model.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from ..errors import ConfigError, one_line
from ..joints import JointTable
from ..memory import check_arrays
from ..tasks.base import ModelBuild, ModelFacts
from .noise import NoiseOptions, RolloutNoise
from .robot_parts import attachments_of, task_of
from .rollout import CompiledRobot
from .rollout_options import RolloutOptions
from .stepping import Stepping

_WINDOW = 0.05  # s between two fall / grip checks: hooks see every step, the window only batches them


def _default_threads() -> int:
    """All CPUs in the main process; 1 in a worker process (the pool already spreads the work)."""
    import multiprocessing

    from ..executors import available_cpus

    return 1 if multiprocessing.parent_process() is not None else available_cpus()


def _need(cond: bool, where: str, problem: str, accepted=None) -> None:
    if not cond:
        raise ConfigError(where, problem, accepted)


def set_numerics(spec: mujoco.MjSpec, values: dict[str, int]) -> None:
    """Set each MJCF numeric ``name`` of ``values`` to its one value, over the model's own where it
    has one: MJX reads its contact slots from such numerics (``max_contact_points``,
    ``max_geom_pairs``), and MuJoCo's own stepping ignores them."""
    for name, value in values.items():
        numeric = spec.numeric(name)
        if numeric is None:
            spec.add_numeric(name=name, data=[float(value)], size=1)
        else:
            numeric.data = [float(value)]
            numeric.size = 1


def servo_schedule(n_steps: int, dt: float, servo_rate: float | None) -> tuple[np.ndarray, np.ndarray]:
    """(times of the servo target updates, index of the update each physics step holds).

    Targets are sent at k / servo_rate, as over a servo bus; a physics step holds the latest one
    sent by its start (a small epsilon keeps a step that starts exactly at an update from rounding
    below it). ``None``: a new target every step."""
    if servo_rate is None:
        return np.arange(n_steps) * dt, np.arange(n_steps)
    period = 1.0 / servo_rate
    hold = period / dt
    if abs(hold - round(hold)) < 1e-9:  # whole steps per update: every round(hold) steps
        steps = max(1, int(round(hold)))
        return np.arange(0, n_steps, steps) * dt, np.arange(n_steps) // steps
    update_of_step = np.floor(np.arange(n_steps) * dt / period + 1e-9).astype(int)
    return np.arange(update_of_step[-1] + 1) * period, update_of_step


def compile_robot(table: JointTable, options: Any) -> CompiledRobot:
    """Build the :class:`CompiledRobot` of ``table``'s robot under the oracle ``options`` (the
    composed options of :func:`~devlearn.oracles.robot_parts.options_class`)."""
    where = f"model {table.mjcf}"
    rollout = options.part(RolloutOptions)
    try:
        spec = mujoco.MjSpec.from_file(str(table.mjcf))
    except Exception as exc:  # a model MuJoCo cannot parse: say which file and why, on one line
        raise ConfigError(where, f"MuJoCo could not load it: {one_line(str(exc))}") from None
    if rollout.timestep is not None:
        spec.option.timestep = rollout.timestep
    msec = dict(table.extra.get("model", {}))

    joint_names = {j.name for j in spec.joints}
    missing = [n for n in table.names if n not in joint_names]
    _need(not missing, where, f"has no joints named {missing} (from {table.source})", sorted(joint_names))
    servo_names = []
    for jname in table.names:
        acts = [a for a in spec.actuators if a.trntype == mujoco.mjtTrn.mjTRN_JOINT and a.target == jname]
        _need(len(acts) == 1, where, f"joint {jname!r} needs exactly one actuator, has {len(acts)}")
        if not acts[0].name:
            acts[0].name = f"devlearn_servo_{jname}"
        servo_names.append(acts[0].name)

    bodies = {b.name for b in spec.bodies}
    root = msec.get("root")
    if root is None:
        free = [j for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_FREE]
        _need(bool(free), where, "has no free joint: name the robot's root body in [model] root")
        root = free[0].parent.name
    _need(root in bodies, where, f"has no body {root!r} ([model] root)", sorted(b for b in bodies if b))

    task = task_of(table, options)
    attachments = attachments_of(table)
    build = ModelBuild(spec, table, root, servo_names, where)
    task.add_sensors(build)
    for att in attachments:
        att.add_sensors(build)
    set_numerics(spec, rollout.mjx_contacts)

    try:
        model = spec.compile()
    except Exception as exc:  # MuJoCo's message spans lines (the error, then the element): one line
        raise ConfigError(where, f"MuJoCo could not compile it: {one_line(str(exc))}") from None
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)

    servo_ids = np.array([model.actuator(a).id for a in servo_names])
    _check_servos(model, table, servo_ids, where)

    # joint ranges of the table must lie inside the model's limits
    for j in table.joints:
        mj = model.joint(j.name)
        _need(int(mj.type[0]) in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)), where,
              f"joint {j.name!r} must be a hinge or a slide")
        if model.jnt_limited[mj.id]:
            lo, hi = model.jnt_range[mj.id]
            _need(lo - 1e-9 <= j.low and j.high <= hi + 1e-9, f"{table.source} joint {j.name!r}",
                  f"range [{j.low}, {j.high}] exceeds the model's limits [{lo}, {hi}]")

    keyframe = -1
    qpos = model.qpos0.copy()
    if "keyframe" in msec:
        keys = [model.key(k).name for k in range(model.nkey)]
        _need(msec["keyframe"] in keys, where, f"has no keyframe {msec['keyframe']!r}", keys)
        keyframe = model.key(msec["keyframe"]).id
        qpos = model.key_qpos[keyframe].copy()
    q_init = np.array([qpos[model.jnt_qposadr[model.joint(n).id]] for n in table.names])

    dt = float(model.opt.timestep)
    _need(dt < rollout.t_end, where if rollout.timestep is None else "option 'timestep'",
          f"the physics step ({dt:g} s{'' if rollout.timestep is not None else ', the MJCF option timestep'}) is not "
          f"shorter than the rollout (t_end = {rollout.t_end:g} s)", "a timestep below t_end (MuJoCo's default: 0.002 s)")
    steps = rollout.t_end / dt
    check_arrays("options 't_end' and 'timestep'", f"t_end = {rollout.t_end:g} s at timestep {dt:g} s asks "
                 f"{steps:,.0f} physics steps of targets and ramps", steps * (len(table) + 4) * 8 * 4)
    end_step = max(1, int(round(rollout.t_end / dt)))
    n_steps = end_step + task.extra_steps(dt)
    times, update_of_step = servo_schedule(n_steps, dt, rollout.servo_rate)
    if rollout.ramp_time > 0:
        u = np.clip(times / rollout.ramp_time, 0.0, 1.0)
        ramp = u * u * (3.0 - 2.0 * u)  # smoothstep
    else:
        ramp = np.ones(len(times))
    chunk = rollout.control_steps(dt)
    data = mujoco.MjData(model)
    if keyframe >= 0:
        mujoco.mj_resetDataKeyframe(model, data, keyframe)
    mujoco.mj_forward(model, data)
    facts = ModelFacts(model, table, root, end_step, n_steps, data, rollout.control_rate, where)
    scorer = task.bind(facts)
    rigs = tuple(att.bind(facts, options.part(att.Options), scorer) for att in attachments)
    stepping = Stepping(model, n_steps, chunk, chunk * max(1, int(round(_WINDOW / (chunk * dt)))),
                        threads=rollout.threads or _default_threads(), keyframe=keyframe)
    height = float(data.subtree_com[model.body(root).id][2])
    noise = RolloutNoise.bind(options.part(NoiseOptions), model, table.names, table.low, table.high, root, keyframe)
    return CompiledRobot(stepping, servo_ids, scorer, rigs, times, update_of_step, q_init, ramp, height, noise)


def _check_servos(model: mujoco.MjModel, table: JointTable, servo_ids: np.ndarray, where: str) -> None:
    """Every driven joint has a position servo whose ctrlrange does not clip the joint's range:
    the oracle sends target angles, which a torque or velocity actuator would read as forces or
    speeds, and a narrower ctrlrange would silently clip the gaits."""
    affine = int(mujoco.mjtBias.mjBIAS_AFFINE)
    for j, a in zip(table.joints, servo_ids):
        name = model.actuator(int(a)).name
        kp = float(model.actuator_gainprm[a, 0])
        bias = model.actuator_biasprm[a]
        position = (int(model.actuator_gaintype[a]) == int(mujoco.mjtGain.mjGAIN_FIXED)
                    and int(model.actuator_biastype[a]) == affine and kp > 0
                    and bias[0] == 0 and bias[1] == -kp and float(model.actuator_gear[a, 0]) == 1.0)
        _need(position, where, f"actuator {name!r} of joint {j.name!r} is not a position servo: "
              "it would read the target angles as torques or speeds", "a <position> actuator (kp > 0, gear 1)")
        if model.actuator_ctrllimited[a]:
            lo, hi = (float(v) for v in model.actuator_ctrlrange[a])
            _need(lo - 1e-9 <= j.low and j.high <= hi + 1e-9, where,
                  f"actuator {name!r} ctrlrange [{lo}, {hi}] would clip joint {j.name!r}'s range [{j.low}, {j.high}]",
                  "a ctrlrange covering the joint table's range, or none")
