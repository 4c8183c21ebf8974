"""Compile a robot for the MuJoCo oracles: its MJCF plus the sensors the oracle measures with.

:func:`compile_robot` reads the MJCF named by a joint table with ``mujoco.MjSpec``, checks that
every joint of the table exists and is driven by exactly one actuator, adds the oracle's sensors
(whole-body CoM, servo torques and velocities, torso gyro, head position, trolley points and hand
forces) so that a user's model needs no devlearn-specific element, compiles it, and disables
MuJoCo's auto-reset so that a blow-up can never pass for a valid state.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from ..errors import ConfigError, one_line
from ..joints import JointTable
from .rollout import CompiledRobot
from .rollout_options import RolloutOptions, TrolleyRolloutOptions
from .stepping import Stepping
from .trolley_hooks import TrolleyRig
from .walk_forward import WalkForward, WalkProbes

_S = mujoco.mjtSensor
_O = mujoco.mjtObj
_WINDOW = 0.05  # s between two fall / grip checks: hooks see every step, the window only batches them


def _default_threads() -> int:
    """All CPUs in the main process; 1 in a worker process (the pool already spreads the work)."""
    import multiprocessing

    from ..executors import available_cpus

    return 1 if multiprocessing.parent_process() is not None else available_cpus()


def _need(cond: bool, where: str, problem: str, accepted=None) -> None:
    if not cond:
        raise ConfigError(where, problem, accepted)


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


def compile_robot(table: JointTable, options: RolloutOptions) -> CompiledRobot:
    """Build the :class:`CompiledRobot` of ``table``'s robot under the oracle ``options``."""
    where = f"model {table.mjcf}"
    try:
        spec = mujoco.MjSpec.from_file(str(table.mjcf))
    except Exception as exc:  # a model MuJoCo cannot parse: say which file and why, on one line
        raise ConfigError(where, f"MuJoCo could not load it: {one_line(str(exc))}") from None
    if options.timestep is not None:
        spec.option.timestep = options.timestep
    msec = dict(table.extra.get("model", {}))
    trolley = table.extra.get("trolley")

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
    sites = {s.name for s in spec.sites}
    root = msec.get("root")
    if root is None:
        free = [j for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_FREE]
        _need(bool(free), where, "has no free joint: name the robot's root body in [model] root")
        root = free[0].parent.name
    _need(root in bodies, where, f"has no body {root!r} ([model] root)", sorted(b for b in bodies if b))

    def sensor(name, stype, otype, oname):
        spec.add_sensor(name=f"devlearn_{name}", type=stype, objtype=otype, objname=oname)
        return f"devlearn_{name}"

    names: dict[str, Any] = {"com": sensor("com", _S.mjSENS_SUBTREECOM, _O.mjOBJ_BODY, root)}
    names["force"] = [sensor(f"frc_{a}", _S.mjSENS_ACTUATORFRC, _O.mjOBJ_ACTUATOR, a) for a in servo_names]
    names["vel"] = [sensor(f"vel_{a}", _S.mjSENS_ACTUATORVEL, _O.mjOBJ_ACTUATOR, a) for a in servo_names]
    for key, stype in (("torso_site", _S.mjSENS_GYRO), ("head_site", _S.mjSENS_FRAMEPOS)):
        if key in msec:
            _need(msec[key] in sites, where, f"has no site {msec[key]!r} ([model] {key})", sorted(s for s in sites if s))
            kw = {"objtype": _O.mjOBJ_SITE, "objname": msec[key]}
            spec.add_sensor(name=f"devlearn_{key}", type=stype, **kw)
            names[key] = f"devlearn_{key}"
    trolley_act = None
    if trolley is not None:
        tw = f"{table.source} [trolley]"
        actuator_names = {a.name for a in spec.actuators}
        _need(trolley["actuator"] in actuator_names, tw, f"no actuator {trolley['actuator']!r} in the model",
              sorted(actuator_names))
        _need(trolley["front_site"] in sites, tw, f"no site {trolley['front_site']!r} in the model")
        _need(trolley["follow_body"] in bodies, tw, f"no body {trolley['follow_body']!r} in the model")
        names["front"] = sensor("front", _S.mjSENS_FRAMEPOS, _O.mjOBJ_SITE, trolley["front_site"])
        # objtype body: the body's centre of mass (xbody would be its frame origin)
        names["follow"] = sensor("follow", _S.mjSENS_FRAMEPOS, _O.mjOBJ_BODY, trolley["follow_body"])
        grips = list(trolley["grip_sites"])
        for g in grips:
            _need(g in sites, tw, f"no site {g!r} in the model (grip_sites)")
        names["grips"] = [sensor(f"grip_{g}", _S.mjSENS_FORCE, _O.mjOBJ_SITE, g) for g in grips]
        trolley_act = trolley["actuator"]

    try:
        model = spec.compile()
    except Exception as exc:  # MuJoCo's message spans lines (the error, then the element): one line
        raise ConfigError(where, f"MuJoCo could not compile it: {one_line(str(exc))}") from None
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)

    adr = lambda n: int(model.sensor_adr[model.sensor(n).id])  # noqa: E731
    force = [adr(n) for n in names["force"]]
    vel = [adr(n) for n in names["vel"]]
    # the per-servo sensors were added in order, so they are contiguous
    assert force == list(range(force[0], force[0] + len(force))) and vel == list(range(vel[0], vel[0] + len(vel)))
    probes = WalkProbes(
        com=adr(names["com"]), servo_force=force[0], servo_velocity=vel[0], n_servos=len(table),
        torso_gyro=adr(names["torso_site"]) if "torso_site" in names else None,
        head_pos=adr(names["head_site"]) if "head_site" in names else None,
    )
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
    end_step = max(1, int(round(options.t_end / dt)))
    n_steps = end_step + int(round(options.settle_time / dt))
    times, update_of_step = servo_schedule(n_steps, dt, options.servo_rate)
    if options.ramp_time > 0:
        u = np.clip(times / options.ramp_time, 0.0, 1.0)
        ramp = u * u * (3.0 - 2.0 * u)  # smoothstep
    else:
        ramp = np.ones(len(times))
    chunk = options.control_steps(dt)
    weight = float(model.body_subtreemass[model.body(root).id] * np.linalg.norm(model.opt.gravity))  # N
    data = mujoco.MjData(model)
    if keyframe >= 0:
        mujoco.mj_resetDataKeyframe(model, data, keyframe)
    mujoco.mj_forward(model, data)
    height = float(data.sensordata[probes.com + 2])
    rig = None
    if trolley is not None:
        if not isinstance(options, TrolleyRolloutOptions):
            raise TypeError(f"a robot with a [trolley] needs TrolleyRolloutOptions, got {type(options).__name__}")
        grip_eqs = []
        for g in trolley["grip_sites"]:
            sid = model.site(g).id
            eqs = tuple(int(e) for e in range(model.neq) if model.eq_objtype[e] == int(_O.mjOBJ_SITE)
                        and sid in (model.eq_obj1id[e], model.eq_obj2id[e]))
            _need(bool(eqs), f"{table.source} [trolley]", f"no equality constraint attaches a hand to grip site {g!r}")
            grip_eqs.append(eqs)
        rig = TrolleyRig(
            actuator=model.actuator(trolley_act).id, front=adr(names["front"]), follow=adr(names["follow"]),
            grips=tuple(adr(n) for n in names.get("grips", ())), grip_equalities=tuple(grip_eqs),
            drive=options.trolley_params(), release=options.grip_params(),
            robot_weight=weight, last_step=end_step, com=probes.com, timestep=dt,
            withdrawal=options.withdraw_params(),
            drive_prm=tuple(tuple(float(v) for v in f[model.actuator(trolley_act).id])
                            for f in (model.actuator_gainprm, model.actuator_biasprm)),  # type: ignore[arg-type]
        )
    stepping = Stepping(model, n_steps, chunk, chunk * max(1, int(round(_WINDOW / (chunk * dt)))),
                        threads=options.threads or _default_threads(), keyframe=keyframe)
    # the cost of transport divides by at least a tenth of the standing height (walk_forward.py)
    task = WalkForward(probes, options.fall_fraction, end_step, n_steps - end_step, weight, 0.1 * height)
    return CompiledRobot(stepping, servo_ids, task, rig, times, update_of_step, q_init, ramp, height)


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
