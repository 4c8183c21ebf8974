"""Batched MuJoCo rollouts of position-servo targets, with falls, divergence and a trolley.

:func:`simulate` steps every candidate of a block in one :class:`mujoco.batch.Batch` (threads
with the GIL released; bit-identical to a loop over one ``MjData`` per simulation at any thread
count). The servo targets of every physics step are precomputed and passed to
``Batch.rollout`` in chunks of ``chunk`` steps; between chunks numpy

* updates the trolley's wheel command from the sensors (the one-way feedback of
  :mod:`devlearn.oracles.trolley`),
* finds falls at the exact physics step (sensors are recorded after every substep), ends those
  simulations there -- they stop stepping, so a rollout that falls at ``t`` costs about
  ``t / t_end`` of a full one -- and
* finds divergence. MuJoCo does not produce NaN when it blows up: by default it silently resets
  the state to ``qpos0``. The oracle disables auto-reset, and here a rise of the warning counters
  ``mjWARN_BADQACC``, ``BADQPOS`` or ``BADQVEL`` (``Batch.rollout`` stops such a simulation) or a
  non-finite sensor value ends the simulation as ``diverged``; a simulation MuJoCo raised in is
  ``diverged`` too, with the message.

Metrics are integrated over the physics steps actually simulated (to the fall, if any).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from .trolley import TrolleyController, TrolleyParams

_DIVERGENCE_WARNINGS = (
    int(mujoco.mjtWarning.mjWARN_BADQACC),
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
)


@dataclass(frozen=True)
class Probes:
    """Addresses (start index in ``sensordata``) of the sensors the oracle added to the model."""

    com: int  # subtreecom of the robot's root body (3)
    servo_force: int  # actuatorfrc of each servo (J)
    servo_velocity: int  # actuatorvel of each servo (J)
    n_servos: int
    torso_gyro: int | None = None  # gyro (3)
    head_pos: int | None = None  # framepos (3)
    front: int | None = None  # framepos of the trolley's front wheel point W (3)
    follow: int | None = None  # framepos of the CoM of the body the trolley follows (3)
    grips: tuple[int, ...] = ()  # force sensors at the grips (3 each)


@dataclass(frozen=True)
class Plan:
    """What one block of rollouts needs besides the targets."""

    model: mujoco.MjModel
    probes: Probes
    servo_actuators: np.ndarray  # actuator id of each servo, joints-table order
    n_steps: int  # physics steps simulated at most: t_end plus the settle time
    chunk: int  # physics steps between two checks / trolley updates
    fall_fraction: float
    trolley_actuator: int | None = None
    trolley: TrolleyParams | None = None
    threads: int = 1
    window: float = 0.05  # s between two fall / grip checks (a whole number of chunks)
    robot_weight: float = 1.0  # N, to express the hands' vertical support as a fraction of it
    keyframe: int = -1  # initial state: -1 for qpos0
    end_step: int | None = None  # step of t_end (None: n_steps); after it only falls are looked for
    grip_equalities: tuple[tuple[int, ...], ...] = ()  # per grip, the equalities holding a hand to it
    grip_strength: float = float("inf")  # N: a hand whose force exceeds it lets go of the handle
    support_limit: float = float("inf")  # fraction of the weight the handle may bear (smoothed): else let go
    support_tau: float = 0.5  # s, time constant of that smoothing


@dataclass
class Outcome:
    """The raw outcome of one simulation (turned into an Evaluation by the oracle)."""

    status: str  # "ok", "fell", "diverged"
    steps: int  # physics steps simulated
    com0: np.ndarray
    com: np.ndarray  # CoM at the end (or at the fall)
    metrics: dict = field(default_factory=dict)
    qpos: np.ndarray | None = None  # (n_steps, nq) when recorded


def initial_com(plan: Plan) -> np.ndarray:
    """The whole-body CoM (3,) of the initial state (qpos0 or the plan's keyframe)."""
    m = plan.model
    d = mujoco.MjData(m)
    if plan.keyframe >= 0:
        mujoco.mj_resetDataKeyframe(m, d, plan.keyframe)
    mujoco.mj_forward(m, d)
    return d.sensordata[plan.probes.com:plan.probes.com + 3].copy()


def simulate(plan: Plan, targets: np.ndarray, record_qpos: bool = False) -> list[Outcome]:
    """Roll out ``targets`` (n, n_steps, J) servo angles; one :class:`Outcome` per row.

    With ``record_qpos`` each outcome's ``qpos`` holds the positions after every simulated step
    (for rendering); steps after a fall or a divergence repeat the last simulated one."""
    m, pr = plan.model, plan.probes
    n, n_steps = targets.shape[0], plan.n_steps
    if targets.shape[1] != n_steps or targets.shape[2] != pr.n_servos:
        raise ValueError(f"targets must be (n, {n_steps}, {pr.n_servos}), got {targets.shape}")
    dt = m.opt.timestep
    b = mjbatch.Batch(m, n, plan.threads)
    sensordata = b.bind("sensordata")  # bound before the first call, or it stays zero
    eq_active = b.bind("eq_active") if plan.grip_equalities else None
    b.reset(keyframe=plan.keyframe)
    sd0 = np.array(sensordata)  # sensors at t = 0 (reset runs mj_forward)
    com0 = sd0[:, pr.com:pr.com + 3].copy()
    z_fall = plan.fall_fraction * com0[:, 2]
    end_step = n_steps if plan.end_step is None else plan.end_step
    com_at_end = np.full((n, 3), np.nan)  # CoM at t_end, for the rollouts still up then

    trolley = None
    if plan.trolley is not None and plan.trolley_actuator is not None:
        trolley = TrolleyController(plan.trolley)
        trolley.reset(sd0[:, pr.front], sd0[:, pr.follow])
    last = sd0  # latest sensor row of every simulation

    acc = {k: np.zeros(n) for k in ("energy", "gyro2", "hy", "hz", "hy2", "hz2", "grip", "grip_up")}
    released_at = np.full((n, len(pr.grips)), np.nan)  # time each hand let go of the handle
    support = np.zeros(n)  # smoothed upward force of the handle on the hands, fraction of the weight
    status = np.array(["ok"] * n, dtype=object)
    steps = np.zeros(n, dtype=int)
    com_end = com0.copy()
    errors: dict[int, str] = {}
    alive = np.arange(n)
    qpos_log = None
    if record_qpos:
        qpos_log = np.empty((n, n_steps, m.nq))
        qpos_log[:] = np.array(b.bind("qpos"))[:, None, :]
    window = plan.chunk * max(1, int(round(plan.window / (plan.chunk * dt))))
    s0 = 0
    while s0 < n_steps and alive.size:
        k = min(window, n_steps - s0)
        ctrl = np.zeros((alive.size, k, m.nu))
        ctrl[:, :, plan.servo_actuators] = targets[alive, s0:s0 + k, :]
        rec, failed = _run_window(b, plan, trolley, alive, ctrl, last, errors, qpos_log, s0)
        last[alive] = rec[:, -1, :]
        warn = np.asarray(b.warning)[alive][:, _DIVERGENCE_WARNINGS, 1].sum(axis=1) > 0
        bad = failed | warn | ~np.all(np.isfinite(rec), axis=(1, 2))

        # first step at which the CoM is below the fall height (record j holds the sensors at s0+j)
        below = rec[:, :, pr.com + 2] < z_fall[alive, None]
        fell = below.any(axis=1) & ~bad
        j_fall = np.where(fell, np.argmax(below, axis=1), k - 1)
        valid = np.arange(k)[None, :] <= j_fall[:, None]
        valid[bad] = False
        if s0 <= end_step < s0 + k:  # record end_step - s0 holds the sensors at t_end
            up = ~(bad | (fell & (j_fall < end_step - s0)))
            com_at_end[alive[up]] = rec[up, end_step - s0, pr.com:pr.com + 3]
        valid &= (s0 + np.arange(k))[None, :] < end_step  # metrics describe the t_end rollout
        _accumulate(acc, alive, rec, valid, pr, dt)
        if eq_active is not None:
            _release_grips(plan, eq_active, released_at, support, alive, rec, valid, (s0 + k) * dt)

        steps[alive] = s0 + np.where(bad, 0, j_fall + 1)
        com_end[alive[fell]] = rec[fell, j_fall[fell], pr.com:pr.com + 3]
        status[alive[fell]] = "fell"
        status[alive[bad]] = "diverged"
        if qpos_log is not None:
            stopped = alive[fell | bad]
            last_step = np.where(bad, s0, s0 + j_fall)[fell | bad]
            for i, st in zip(stopped, last_step):
                qpos_log[i, st + 1:] = qpos_log[i, st]
        alive = alive[~(fell | bad)]
        s0 += k
    if alive.size:  # still up after the settle time: the distance is the one at t_end
        if end_step == n_steps:  # no settle time: the sensors of the state after the last step
            b.forward(ids=alive)
            com_at_end[alive] = np.array(sensordata)[alive][:, pr.com:pr.com + 3]
        com_end[alive] = com_at_end[alive]
        steps[alive] = end_step

    out = []
    total_mg = plan.robot_weight
    for i in range(n):
        ns = max(min(int(steps[i]), end_step), 1)
        metrics = {
            "energy": float(acc["energy"][i]),
            "torso_oscillation": float(np.sqrt(acc["gyro2"][i] / ns)) if pr.torso_gyro is not None else float("nan"),
            "head_oscillation": float(np.sqrt(max(acc["hy2"][i] / ns - (acc["hy"][i] / ns) ** 2, 0.0)
                                              + max(acc["hz2"][i] / ns - (acc["hz"][i] / ns) ** 2, 0.0)))
            if pr.head_pos is not None else float("nan"),
            "time_to_fall": float(steps[i] * dt) if status[i] == "fell" else float("nan"),
            "lateral": float(com_end[i, 1] - com0[i, 1]),
            "com_height": float(com_end[i, 2]),
        }
        if pr.grips:
            metrics["hand_force"] = float(acc["grip"][i] / ns)
            metrics["grip_released"] = float(np.nanmin(released_at[i])) if np.isfinite(released_at[i]).any() \
                else float("nan")
            metrics["hand_support"] = float(acc["grip_up"][i] / ns / total_mg)
        if i in errors:
            metrics["error"] = errors[i]
        out.append(Outcome(str(status[i]), int(steps[i]), com0[i].copy(), com_end[i].copy(), metrics,
                           None if qpos_log is None else qpos_log[i]))
    return out


def _run_window(b, plan: Plan, trolley: TrolleyController | None, alive: np.ndarray, ctrl: np.ndarray,
                last: np.ndarray, errors: dict[int, str], qpos_log: np.ndarray | None = None,
                s0: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Step the ``alive`` simulations through ``ctrl`` (n, k, nu), updating the trolley command every
    ``plan.chunk`` steps from the latest sensors. Returns the sensors of every step and the mask of
    the simulations MuJoCo raised in (their records are NaN)."""
    n, k, _ = ctrl.shape
    nsd = plan.model.nsensordata
    pr = plan.probes
    rec = np.empty((n, k, nsd))
    failed = np.zeros(n, dtype=bool)
    if trolley is not None:
        front, follow, d0 = last[alive, pr.front], last[alive, pr.follow], trolley.d0[alive]
    ids = alive
    record = ("sensordata", "qpos") if qpos_log is not None else ("sensordata",)
    j = 0
    while j < k:
        c = min(plan.chunk, k - j)
        if trolley is not None:
            ctrl[:, j:j + c, plan.trolley_actuator] = trolley.command(front, follow, d0=d0)[:, None]
        buf = np.empty((n, c, nsd))
        try:
            got = b.rollout(c, control=ctrl[:, j:j + c], record=record, ids=ids, out={"sensordata": buf})
        except mjbatch.SimulationError as exc:  # MuJoCo raised in some simulations; the others ran
            new = np.isin(alive, exc.ids) & ~failed
            for i in alive[new]:
                errors[int(i)] = b.error(int(i)) or str(exc)
            failed |= new
        else:
            if qpos_log is not None:
                qpos_log[alive, s0 + j:s0 + j + c] = got["qpos"]
        buf[failed] = np.nan
        rec[:, j:j + c] = buf
        if trolley is not None:
            front, follow = buf[:, -1, pr.front], buf[:, -1, pr.follow]
        j += c
    return rec, failed


def _release_grips(plan: Plan, eq_active: np.ndarray, released_at: np.ndarray, support: np.ndarray,
                   rows: np.ndarray, rec: np.ndarray, valid: np.ndarray, t: float) -> None:
    """The hands let go of the handle (their equalities switch off, for good) when one is pulled or
    pushed harder than ``grip_strength``, or when the handle has borne more than ``support_limit``
    of the robot's weight on average over the last ``support_tau`` seconds: the trolley guides the
    robot, it does not carry it."""
    grips = plan.probes.grips
    k = rec.shape[1]
    up = sum(rec[:, :, a + 2] for a in grips) / plan.robot_weight  # (n, k)
    w = valid.astype(float)
    mean_up = (w * up).sum(axis=1) / np.maximum(w.sum(axis=1), 1.0)
    alpha = 1.0 - np.exp(-k * plan.model.opt.timestep / plan.support_tau)
    support[rows] += alpha * (mean_up - support[rows])
    carried = support[rows] > plan.support_limit
    for g, a in enumerate(grips):
        force = np.linalg.norm(rec[:, :, a:a + 3], axis=2)
        over = (np.any((force > plan.grip_strength) & valid, axis=1) | carried) & np.isnan(released_at[rows, g])
        if over.any():
            sims = rows[over]
            released_at[sims, g] = t
            for e in plan.grip_equalities[g]:
                eq_active[sims, e] = 0.0


def _accumulate(acc: dict, rows: np.ndarray, rec: np.ndarray, valid: np.ndarray, pr: Probes, dt: float) -> None:
    w = valid.astype(float)
    f = rec[:, :, pr.servo_force:pr.servo_force + pr.n_servos]
    v = rec[:, :, pr.servo_velocity:pr.servo_velocity + pr.n_servos]
    acc["energy"][rows] += np.einsum("nk,nk->n", w, np.abs(f * v).sum(axis=2)) * dt
    if pr.torso_gyro is not None:
        g = rec[:, :, pr.torso_gyro:pr.torso_gyro + 3]
        acc["gyro2"][rows] += np.einsum("nk,nk->n", w, (g * g).sum(axis=2))
    if pr.head_pos is not None:
        hy, hz = rec[:, :, pr.head_pos + 1], rec[:, :, pr.head_pos + 2]
        acc["hy"][rows] += (w * hy).sum(axis=1)
        acc["hz"][rows] += (w * hz).sum(axis=1)
        acc["hy2"][rows] += (w * hy * hy).sum(axis=1)
        acc["hz2"][rows] += (w * hz * hz).sum(axis=1)
    for a in pr.grips:
        fg = rec[:, :, a:a + 3]
        acc["grip"][rows] += (w * np.linalg.norm(fg, axis=2)).sum(axis=1)
        acc["grip_up"][rows] += (w * fg[:, :, 2]).sum(axis=1)
