"""Stepping a batch of MuJoCo simulations: controls in, sensors out, hooks between windows.

:func:`step_batch` runs every row of a block in one :class:`mujoco.batch.Batch` (threads with the
GIL released; bit-identical to a loop over one ``MjData`` per simulation at any thread count). It
knows nothing of robots or tasks. Between two *chunks* (``Stepping.chunk`` physics steps) each
:class:`Hook` may write its actuators' controls from the latest sensors; after each *window* (a
whole number of chunks) each hook sees the sensors of every step and may end simulations. An ended
simulation stops stepping, so a rollout ended at ``t`` costs about ``t / t_end`` of a full one.

Each simulation starts from the model's initial state, or as a :class:`Start` departs from it (its
own model values and initial state: the rollout noise, :mod:`devlearn.oracles.noise`), in one order
for a block and a lone ``MjData`` (:func:`start_data`).

Divergence is found here, for every task: MuJoCo does not produce NaN when it blows up (it resets
the state to ``qpos0``, which the oracle disables), so a rise of the warning counters
``mjWARN_BADQACC``, ``BADQPOS`` or ``BADQVEL`` (``Batch.rollout`` stops such a simulation), a
non-finite sensor value, or an exception MuJoCo raised in a simulation ends it as ``diverged``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from .hooks import DIVERGED, RAN_OUT, Hook, Stepped, Window

_DIVERGENCE_WARNINGS = (
    int(mujoco.mjtWarning.mjWARN_BADQACC),
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
)


def diverged(warning_counts: np.ndarray, sensors: np.ndarray) -> np.ndarray:
    """(n,) True where a simulation diverged: MuJoCo counted a divergence warning
    (``warning_counts`` (n, mjNWARNING), the counters' ``number``) or a sensor value is not finite
    (``sensors`` (n, ...)). One rule for :func:`step_batch` and a lone ``MjData`` (the Gymnasium env)."""
    warned = np.asarray(warning_counts)[:, _DIVERGENCE_WARNINGS].sum(axis=1) > 0
    finite = np.isfinite(np.asarray(sensors)).reshape(len(warned), -1).all(axis=1)
    return warned | ~finite


@dataclass(frozen=True)
class Stepping:
    """How a block is stepped: the model, how long, and how often hooks are called."""

    model: mujoco.MjModel
    n_steps: int  # physics steps simulated at most
    chunk: int  # physics steps between two control updates of the hooks
    window: int  # physics steps between two window calls of the hooks (a multiple of chunk)
    threads: int = 1
    keyframe: int = -1  # initial state: -1 for qpos0

    def window_at(self, s0: int) -> int:
        """Physics steps of the window that starts at step ``s0`` (the last one may be short)."""
        return min(self.window, self.n_steps - s0)

    def chunk_at(self, s: int) -> int:
        """Physics steps of the chunk that starts at step ``s`` (the last one may be short)."""
        return min(self.chunk, self.n_steps - s)


@dataclass(frozen=True)
class Start:
    """How each simulation of a block departs from the shared model and its initial state (rollout
    noise): per-simulation values ``model`` (n, ...) of some ``MjModel`` array fields, given through
    ``Batch.expand``, and the initial ``qpos`` (n, nq) and ``qvel`` (n, nv) replacing the reset's.

    One order for a block (:func:`step_batch`) and a lone ``MjData`` (:func:`start_data`): the
    model's values; its derived constants computed again when a value ``mj_setConst`` reads changed
    (masses, inertias), since the solver's regularisation and the actuators' scales follow them;
    the reset; the state; the forward pass the hooks' :meth:`Hook.start` reads."""

    model: Mapping[str, np.ndarray] = field(default_factory=dict)
    qpos: np.ndarray | None = None
    qvel: np.ndarray | None = None

    @property
    def set_const(self) -> bool:
        """Whether a field of ``model`` is one ``mj_setConst`` reads."""
        return any(name in mujoco.MjModel._setconst_inputs for name in self.model)


def start_data(model: mujoco.MjModel, data: mujoco.MjData, keyframe: int, start: Start | None = None,
               row: int = 0) -> None:
    """Put a lone ``data`` in its initial state (``keyframe``, -1 for qpos0), with ``start``'s row
    ``row`` written first into ``model`` (the caller's own copy), then forwarded: what
    :func:`step_batch` does to each of its simulations."""
    if start is not None:
        for name, values in start.model.items():
            getattr(model, name)[:] = values[row]
        if start.set_const:
            mujoco.mj_setConst(model, data)
    if keyframe >= 0:
        mujoco.mj_resetDataKeyframe(model, data, keyframe)
    else:
        mujoco.mj_resetData(model, data)
    if start is not None:
        if start.qpos is not None:
            data.qpos[:] = start.qpos[row]
        if start.qvel is not None:
            data.qvel[:] = start.qvel[row]
    mujoco.mj_forward(model, data)


def _start_batch(b: mjbatch.Batch, keyframe: int, start: Start) -> None:
    """:func:`start_data` for every simulation of ``b``."""
    for name, values in start.model.items():
        b.expand(name)[:] = values
    if start.set_const:
        b.set_const()
    state = {name: b.bind(name) for name in ("qpos", "qvel") if getattr(start, name) is not None}
    b.reset(keyframe=keyframe, stage=int(mujoco.mjtStage.mjSTAGE_NONE))
    for name, bound in state.items():
        bound[:] = getattr(start, name)
    b.forward()


def _overrides(hook: Hook, name: str) -> bool:
    """Whether ``hook`` has its own ``name`` method (the base class's do nothing, and are not called)."""
    return getattr(type(hook), name) is not getattr(Hook, name)


class Block:
    """The hooks of one block of simulations and the sensors they read, called in the order and at
    the steps :func:`step_batch` calls them. The one dispatcher of every stepping loop: step_batch
    (a block of n rows, a window at a time) and the Gymnasium env (a block of one row, a physics step
    at a time) both step through it, so a hook cannot see one of them differently.

    ``latest`` (n, nsensordata) holds the latest sensors of every simulation: the caller writes them
    with :meth:`observe` after each chunk (or step), and :meth:`control` hands them to the hooks."""

    def __init__(self, stepping: Stepping, hooks: Sequence[Hook]):
        self.stepping = stepping
        self.hooks = list(hooks)
        self._controllers = [hook for hook in self.hooks if _overrides(hook, "control")]
        self._watchers = [hook for hook in self.hooks if _overrides(hook, "window")]
        self.latest = np.zeros((0, stepping.model.nsensordata))

    def start(self, sensors: np.ndarray, bound: dict[str, np.ndarray]) -> None:
        """Every hook's :meth:`Hook.start`, with the sensors at t = 0 (n, nsensordata), kept as ``latest``."""
        self.latest = np.array(sensors, dtype=float)
        for hook in self.hooks:
            hook.start(self.latest, bound)

    def observe(self, rows: np.ndarray, sensors: np.ndarray) -> None:
        """The latest sensors (rows, nsensordata) of the simulations ``rows``."""
        self.latest[rows] = sensors

    def control(self, rows: np.ndarray, ctrl: np.ndarray) -> None:
        """The hooks write their controls of the next chunk, ``ctrl`` (rows, chunk, nu), from the
        latest sensors of ``rows``."""
        if self._controllers:
            latest = self.latest[rows]
            for hook in self._controllers:
                hook.control(rows, ctrl, latest)

    def window(self, s0: int, rows: np.ndarray, sensors: np.ndarray, bad: np.ndarray) -> Window:
        """Hand the window that starts at step ``s0`` to the hooks in their order: the sensors
        (rows, k', nsensordata) of its steps and the mask of the rows that diverged in it. A window
        simulated only up to ``k' < k`` steps (a one-row block that stopped at a fall) is padded to
        its full length with its last sensors: the steps a block simulates past a fall and masks,
        so every hook computes what it computes there. Returns the window, with the hooks' ends."""
        k = self.stepping.window_at(s0)
        if sensors.shape[1] < k:
            sensors = np.concatenate([sensors, np.repeat(sensors[:, -1:], k - sensors.shape[1], axis=1)], axis=1)
        w = Window(s0, rows, sensors, bad, self.stepping.model.opt.timestep)
        for hook in self._watchers:
            hook.window(w)
        return w

    def finish(self, rows: np.ndarray, sensors: np.ndarray) -> None:
        """Every hook's :meth:`Hook.finish`, with the final sensors of the simulations that ran out."""
        for hook in self.hooks:
            hook.finish(rows, sensors)


class LoneBlock:
    """A block of one simulation, a lone ``MjData``, stepped one physics step at a time as
    :func:`step_batch` steps a row of a block: the hooks' controls at each chunk's start
    (:meth:`Block.control`), the servo targets held over the step, the step and the divergence rule
    (:func:`step_data`), and the window handed to the hooks (:meth:`Block.window`) at its end. For a
    caller that learns the servo targets as it goes (the Gymnasium env), where step_batch is given
    them all at once: the hooks see NaN in the servo actuators' columns of the chunk they write (the
    targets to come), and a control a hook writes there wins over the target, as in step_batch.

    A hook that ends the row does it when its window is handed over; a caller that must stop at the
    step itself passes ``stop`` to :meth:`step` (the rule that hook applies to each step's
    sensors): the window is then handed over at that step, padded (:meth:`Block.window`), and the
    row ends for the hook's reason, at that step, with the state of that step."""

    _ROW = np.zeros(1, dtype=int)  # the simulation is row 0 of its block

    def __init__(self, stepping: Stepping, data: mujoco.MjData, servo_actuators: np.ndarray,
                 hooks: Sequence[Hook], bound: dict[str, np.ndarray], model: mujoco.MjModel | None = None):
        """Start the hooks on the state of ``data`` (forwarded); ``bound`` holds the (1, ...) views
        of the data and model fields the hooks write. ``model`` defaults to ``stepping.model``."""
        self.stepping = stepping
        self.model = stepping.model if model is None else model
        self.data = data
        self.servo_actuators = servo_actuators
        self.block = Block(stepping, hooks)
        self.block.start(data.sensordata[None], bound)
        self.steps = 0  # physics steps simulated and kept
        self.end = RAN_OUT  # RAN_OUT while it runs, DIVERGED, or the reason a hook ended it
        self._window: list[np.ndarray] = []  # sensors of the current window's steps
        self._chunk_ctrl = np.zeros((0, self.model.nu))  # the hooks' controls of the current chunk

    @property
    def latest(self) -> np.ndarray:
        """The sensors the hooks read (nsensordata,): those of the last step kept, or t = 0."""
        return self.block.latest[0]

    def step(self, servo_target: np.ndarray, stop: Callable[[np.ndarray], bool] | None = None) -> str:
        """One physics step with the servo actuators at ``servo_target``; ``stop(sensors)`` True ends
        the window at this step (see the class). Returns :attr:`end`."""
        st, d, s = self.stepping, self.data, self.steps
        if self.end != RAN_OUT or s >= st.n_steps:
            raise RuntimeError("LoneBlock.step called on a simulation that has ended")
        if s % st.chunk == 0:
            ctrl = np.zeros((1, st.chunk_at(s), self.model.nu))
            ctrl[:, :, self.servo_actuators] = np.nan  # the targets to come are not known yet
            self.block.control(self._ROW, ctrl)
            self._chunk_ctrl = ctrl[0]
        ctrl_s = self._chunk_ctrl[s % st.chunk].copy()
        servo = ctrl_s[self.servo_actuators]
        ctrl_s[self.servo_actuators] = np.where(np.isnan(servo), servo_target, servo)  # a hook's control wins
        d.ctrl[:] = ctrl_s
        sd = step_data(self.model, d)  # the record of step s, as Batch.rollout's
        if sd is None:
            self.end = DIVERGED
            return self.end
        self.block.observe(self._ROW, sd[None])
        self._window.append(sd)
        self.steps = s + 1
        stopped = stop is not None and stop(sd)
        if stopped or self.steps % st.window == 0 or self.steps == st.n_steps:
            s0 = s // st.window * st.window
            w = self.block.window(s0, self._ROW, np.array(self._window)[None], np.zeros(1, dtype=bool))
            self._window = []
            if w.ended[0]:
                if s0 + int(w.last[0]) != s:
                    raise RuntimeError(f"a hook ended the simulation at step {s0 + int(w.last[0])}, "
                                       f"not at step {s}, the last one simulated: pass its rule as stop")
                self.end = str(w.reason[0])
            elif stopped:
                raise RuntimeError(f"stop ended the window at step {s} but no hook ended the simulation")
        return self.end


def step_data(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray | None:
    """One physics step of a lone ``MjData`` with :func:`step_batch`'s divergence rule: the sensors
    after it (a copy, as ``Batch.rollout`` records them), or None where it diverged (MuJoCo raised,
    counted a divergence warning, or a sensor is not finite)."""
    try:
        mujoco.mj_step(model, data)
    except Exception:  # noqa: BLE001 - MuJoCo raised: the simulation is over
        return None
    sensors = data.sensordata.copy()
    counts = np.array([[data.warning[w].number for w in range(len(data.warning))]])
    return None if diverged(counts, sensors[None])[0] else sensors


def step_batch(stepping: Stepping, servo_ctrl: np.ndarray, servo_actuators: np.ndarray,
               hooks: Sequence[Hook], record_qpos: bool = False, start: Start | None = None) -> Stepped:
    """Step ``servo_ctrl`` (n, n_steps, J), the controls of ``servo_actuators``, through ``hooks``,
    each simulation from the model's initial state or as ``start`` departs from it."""
    m = stepping.model
    n, n_steps = servo_ctrl.shape[0], stepping.n_steps
    b = mjbatch.Batch(m, n, stepping.threads)
    sensordata = b.bind("sensordata")  # bound before the first call, or it stays zero
    bound = {name: b.bind(name) for hook in hooks for name in hook.binds}
    if start is None:
        b.reset(keyframe=stepping.keyframe)
    else:
        clash = sorted(set(start.model) & {name for hook in hooks for name in hook.expands})
        if clash:  # a hook sets its expanded fields for every simulation: it would undo the start's
            raise ValueError(f"model fields {clash} are both a start's and a hook's")
        _start_batch(b, stepping.keyframe, start)
    bound.update({name: b.expand(name) for hook in hooks for name in hook.expands})
    block = Block(stepping, hooks)
    block.start(np.array(sensordata), bound)  # t = 0 after reset's mj_forward
    ctrl = np.zeros((n, n_steps, m.nu))  # every control of the block; the hooks add theirs chunk by chunk
    ctrl[:, :, servo_actuators] = servo_ctrl

    ends = np.array([RAN_OUT] * n, dtype=object)
    steps = np.zeros(n, dtype=int)
    errors: dict[int, str] = {}
    alive = np.arange(n)
    qpos_log = None
    if record_qpos:
        qpos_log = np.empty((n, n_steps, m.nq))
        qpos_log[:] = np.array(b.bind("qpos"))[:, None, :]
    s0 = 0
    while s0 < n_steps and alive.size:
        k = stepping.window_at(s0)
        rec, failed = _run_window(b, block, alive, ctrl, k, errors, qpos_log, s0)
        bad = failed | diverged(b.warning[alive, :, 1], rec)
        w = block.window(s0, alive, rec, bad)
        ended = w.ended
        stop = ended | bad
        steps[alive] = s0 + np.where(bad, 0, w.last + 1)
        if stop.any():
            ends[alive[ended]] = w.reason[ended]
            ends[alive[bad]] = DIVERGED
            if qpos_log is not None:
                for i, st in zip(alive[stop], np.where(bad, s0, s0 + w.last)[stop]):
                    qpos_log[i, st + 1:] = qpos_log[i, st]
            alive = alive[~stop]
        s0 += k
    if alive.size:
        b.forward(ids=alive)
        block.finish(alive, np.array(sensordata)[alive])
    return Stepped(ends, steps, errors, qpos_log)


def _run_window(b, block: Block, alive: np.ndarray, ctrl: np.ndarray, k: int, errors: dict[int, str],
                qpos_log: np.ndarray | None, s0: int) -> tuple[np.ndarray, np.ndarray]:
    """Step the ``alive`` simulations through steps ``s0`` to ``s0 + k`` of ``ctrl`` (n, n_steps, nu),
    letting the hooks of ``block`` write their controls every chunk. Returns the sensors of
    every step and the mask of the simulations MuJoCo raised in (their records are NaN)."""
    n = alive.size
    everyone = n == b.nsim  # no ids to pass: MuJoCo steps every simulation
    ids = None if everyone else alive
    stepping = block.stepping
    nsd = stepping.model.nsensordata
    rec = np.empty((n, k, nsd))
    failed = np.zeros(n, dtype=bool)
    record = ("sensordata", "qpos") if qpos_log is not None else ("sensordata",)
    j = 0
    while j < k:
        c = min(stepping.chunk, k - j)
        a = s0 + j
        chunk = np.ascontiguousarray(ctrl[:, a:a + c]) if everyone else ctrl[alive, a:a + c]
        block.control(alive, chunk)
        buf = np.empty((n, c, nsd))
        try:
            got = b.rollout(c, control=chunk, record=record, ids=ids, out={"sensordata": buf})
        except mjbatch.SimulationError as exc:  # MuJoCo raised in some simulations; the others ran
            new = np.isin(alive, exc.ids) & ~failed
            for i in alive[new]:
                errors[int(i)] = b.error(int(i)) or str(exc)
            failed |= new
        else:
            if qpos_log is not None:
                qpos_log[alive, a:a + c] = got["qpos"]
        if failed.any():
            buf[failed] = np.nan
        rec[:, j:j + c] = buf
        block.observe(alive, buf[:, -1])
        j += c
    return rec, failed
