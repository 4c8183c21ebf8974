"""A fitness oracle for any MJCF robot plus its joint table: motor primitives rolled out in MuJoCo.

The robot is described by data only (see ``docs/bring-your-own-robot.md``): an MJCF model and a
joint table (``joints.toml``, :mod:`devlearn.joints`) whose ``[model]`` section names the MJCF file
and, optionally, the bodies and sites the oracle measures; whose ``[task]`` names the task that
scores a rollout (:mod:`devlearn.tasks`; default ``walk-forward``); and whose other sections name
its attachments (:mod:`devlearn.attachments`: ``[trolley]``). ``acroban``
(:mod:`devlearn.oracles.acroban`) is one configuration.

The run may choose another task (option ``task``) or primitive (``primitive``,
``primitive_options``) than the table's: :class:`~devlearn.oracles.rollout_options.RobotChoice`.

For each candidate (paper IV): the parameters of every joint of the table -- by default the 9 of
the paper's CPG, or those of the table's ``[primitive]`` (:mod:`devlearn.primitives`) -- give its
target angle at every physics step, fed to the joint's position
actuator for ``t_end`` seconds (paper: 9 s) and scored by the task; a rollout that blows up is
``diverged`` (NaN fitness), never a number (:mod:`devlearn.oracles.stepping`).

The options are the rollout's (:mod:`devlearn.oracles.rollout_options`), its noise's
(:mod:`devlearn.oracles.noise`), the task's and the attachments', composed
(:mod:`devlearn.oracles.robot_parts`). The rollout is deterministic; with noise on it is perturbed
by draws from the candidate's own seed, so one seed still gives one rollout. With noise off (the
default) the seed is never read.
"""

from __future__ import annotations

import dataclasses
import math
import os
from abc import abstractmethod
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ..errors import ConfigError
from ..evaluation import Evaluation, Status
from ..joints import DEFAULT_PRIMITIVE, JointTable
from ..maturation import ParameterLayout
from ..options import compose_options, options_as_dict
from ..primitives import Primitive, build_primitive, choose_primitive, refuse_primitive_keys
from ..registry import oracles
from ..score import ScoreReading
from ..seeding import evaluation_seeds
from .base import Oracle
from .noise import NoiseOptions
from .robot_parts import DEFAULT_TASK, options_class, task_class, with_task
from .rollout_options import RobotChoice, RolloutOptions, TableOption

if TYPE_CHECKING:  # mujoco is imported when a robot is compiled, not when devlearn is
    import mujoco

    from .rollout import CompiledRobot


class _DefaultOptions:
    """``Options`` of a MuJoCo oracle class: the options of its default table, composed when first
    asked for (its task and attachments are plugins, found by name then, not at import)."""

    def __get__(self, obj: Any, owner: type) -> type:
        return owner.default_options_class()  # type: ignore[attr-defined]


class MujocoOracle(Oracle):
    """Base of the MuJoCo oracles: a joint table + its MJCF; subclasses say where the table is."""

    Options = _DefaultOptions()
    name = "mujoco"
    options: Any  # the composed options of options_class()

    def __init__(self, options: Any = None):
        # the run's task decides which options exist, so it is read from the raw options, as the table
        self.table = with_task(self._load_table(options), raw_option(options, "task"),
                               f"oracle {self.name!r} option 'task'")
        refuse_primitive_keys(options, {f.name for f in dataclasses.fields(self.options_class())}, self.table,
                              f"oracle {self.name!r}")
        super().__init__(options)
        if self.table.mjcf is None:
            raise ConfigError(f"oracle {self.name!r} joint table", f"{self.table.source} has no [model] mjcf entry")
        if not self.table.mjcf.exists():
            raise ConfigError(f"oracle {self.name!r} model", f"MJCF file not found: {self.table.mjcf}")
        primitive, self.primitive = self._build_primitive()
        # what ran, recorded: the task, the primitive and every option of the primitive
        self.options = dataclasses.replace(
            self.options, task=str(self.table.extra.get("task", {}).get("name", DEFAULT_TASK)),
            primitive=primitive, primitive_options=options_as_dict(self.primitive.options), curve=None)
        self._layout = ParameterLayout(self.table, primitive=self.primitive)
        self._compiled: CompiledRobot | None = None  # built lazily in each process (not pickled)
        self.compiled  # noqa: B018 - compile once here so that a bad model fails at construction
        if self.options.backend == "mjx":  # a missing JAX, or what MJX cannot run, fails here too
            from .mjx.device import check_supported

            check_supported(self.compiled, self.options.mjx_scoring)

    def _build_primitive(self) -> tuple[str, Primitive]:
        """The run's primitive, by name (:func:`~devlearn.primitives.choose_primitive`: its ``primitive``
        and ``primitive_options`` over the table's ``[primitive]``), with the CPG's ``curve`` routed to it."""
        o = self.options
        name, options = choose_primitive(self.table, o.primitive, o.primitive_options)
        if o.curve is not None:
            if name != DEFAULT_PRIMITIVE:
                raise ConfigError(f"oracle {self.name!r} option 'curve'", f"is the {DEFAULT_PRIMITIVE} primitive's, "
                                  f"and this run's primitive is {name!r}", f"primitive_options={{...}} of {name!r}")
            options = {**options, "curve": o.curve}
        return name, build_primitive(name, self.table, options)

    @abstractmethod
    def _load_table(self, options: Any) -> JointTable:
        """The robot's joint table (each concrete oracle says where it comes from), read before the
        options are built: the table decides which options exist."""

    def options_class(self) -> type:
        """The rollout's, the table's task's and attachments' options, and this oracle's own."""
        return options_class(f"{type(self).__name__}Options", self.table, self.own_options, self.own_defaults)

    @classmethod
    def default_options_class(cls) -> type:
        """The options of a table with no ``[task]`` and no attachment: the rollout's, its noise's,
        the walk's and this oracle's own."""
        return compose_options(f"{cls.__name__}Options",
                               [RolloutOptions, RobotChoice, NoiseOptions, task_class(None).Options, *cls.own_options],
                               cls.own_defaults)

    own_options: ClassVar[tuple[type, ...]] = ()  # an oracle's own option parts (the mjcf oracle's ``joints``)
    own_defaults: ClassVar[dict[str, Any]] = {}  # its calibration of its parts' options

    @property
    def fitness_unit(self) -> str:  # type: ignore[override]
        """The task's unit ("m" for a walk's distance)."""
        return task_class(self.table).unit

    @property
    def score_name(self) -> str:  # type: ignore[override]
        """What the fitness measures, in the task's words ("distance walked")."""
        return task_class(self.table).score_name

    @property
    def reading(self) -> ScoreReading:
        """The task's reading of the score (a walk's distance in m, a reach's cost)."""
        return task_class(self.table).score_reading()

    @property
    def failure(self) -> str:  # type: ignore[override]
        """The task's word for a failed evaluation ("fell")."""
        return task_class(self.table).failure

    # -- pickling: ship options only, rebuild the model in the worker -----------------------------
    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["_compiled"] = None
        return state

    @property
    def layout(self) -> ParameterLayout:
        return self._layout

    @property
    def fitness_scale(self) -> float:
        """The task's: one characteristic amount of its score (a walk's standing CoM height)."""
        return self.compiled.task.fitness_scale

    @property
    def metric_names(self) -> tuple[str, ...]:
        """The task's metrics, then each attachment's (read from the compiled robot)."""
        return self.compiled.metric_names

    @property
    def compiled(self) -> CompiledRobot:
        """The compiled robot (model, stepping, task, trolley) of this process, shared by every
        oracle of the process with the same table, options and MJCF file (:func:`_compiled_robot`):
        copy its model before changing it."""
        if self._compiled is None:
            self._compiled = _compiled_robot(self.table, self.options)
        return self._compiled

    def prepare(self) -> None:
        self.compiled  # noqa: B018 - compiles (or finds) this process's robot

    @property
    def model(self) -> mujoco.MjModel:
        """The ``mujoco.MjModel`` this oracle simulates (sensors added, auto-reset disabled)."""
        return self.compiled.model


    def targets(self, params: np.ndarray) -> np.ndarray:
        """Servo targets (n, n_steps, J) of every physics step: the CPG sampled at ``servo_rate``,
        blended in by the start ramp and held between updates; computed candidate by candidate, so
        a candidate's targets never depend on the batch."""
        c = self.compiled
        x = np.atleast_2d(params)
        coarse = np.empty((len(x), len(c.times), len(self.table)))
        for i in range(len(x)):
            coarse[i] = self.primitive.targets(x[i][None, :], c.times)[0]
        coarse -= c.q_init
        coarse *= c.ramp[None, :, None]
        coarse += c.q_init
        return coarse[:, c.update_of_step]

    def evaluate(self, params: np.ndarray, seeds: Sequence[np.random.SeedSequence]) -> list[Evaluation]:
        x = np.atleast_2d(self._layout.validate(params))
        if len(seeds) != len(x):
            raise ValueError(f"need one seed per candidate: {len(x)} candidates, {len(seeds)} seeds")
        results: list[Evaluation | None] = [None] * len(x)
        runnable = []
        for i in range(len(x)):  # a candidate whose CPG cannot be built (period <= 0) is an error
            try:
                self.primitive.targets(x[i][None, :], np.zeros(1))
                runnable.append(i)
            except ValueError as exc:
                results[i] = Evaluation(math.nan, Status.ERROR, 0.0, {"error": str(exc)})
        for a in range(0, len(runnable), self.options.max_block):
            rows = runnable[a:a + self.options.max_block]
            records = self._rollout(x[rows], [seeds[i] for i in rows])
            for i, rec in zip(rows, records):
                results[i] = rec
        assert all(r is not None for r in results)
        return results  # type: ignore[return-value]

    def _rollout(self, params: np.ndarray, seeds: Sequence[np.random.SeedSequence]) -> list[Evaluation]:
        """The records of a block of candidates on the options' backend. MJX runs no noise (refused
        when the oracle is built) and computes the targets itself where the primitive has a device
        port (:mod:`.mjx.targets`): a block then ships its parameters, not (n, n_steps, J) targets."""
        if self.options.backend == "mjx":
            from .mjx.backend import rollout_params

            return rollout_params(self.compiled, self.primitive, params, self.targets, self.options.max_block,
                                  self.options.mjx_scoring, self.options.part(RolloutOptions).mjx_solver)
        return self.compiled.rollout(self.targets(params), seeds=seeds)[0]

    def replay(self, params: np.ndarray,
               seed: np.random.SeedSequence | None = None) -> tuple[Evaluation, np.ndarray]:
        """One candidate's record and the positions (n_steps, nq) of every physics step (to render),
        on the CPU backend whatever ``backend`` says: the positions are recorded there only. With
        noise on, ``seed`` is the evaluation's; by default the one ``devlearn evaluate`` uses with
        its default ``--seed 0``, so a render shows the rollout that command scores."""
        x = self._layout.validate(params, "--params")
        if x.ndim != 1:
            raise ConfigError("--params", f"expected one vector, got shape {x.shape}", f"({self._layout.dim},)")
        if seed is None:
            seed = evaluation_seeds(0, 0, 1)[0]
        records, qpos = self.compiled.rollout(self.targets(x[None, :]), record_qpos=True, seeds=[seed])
        assert qpos is not None
        return records[0], qpos[0]


_COMPILED: OrderedDict[tuple, CompiledRobot] = OrderedDict()
_COMPILED_KEEP = 8  # robots kept per process: a curriculum's stages, a few campaigns' oracles


def _compiled_robot(table: JointTable, options: Any) -> CompiledRobot:
    """The compiled robot of (table, options), built once per process and kept.

    The loop ships a fresh copy of the oracle (options only) with every chunk of every batch, and
    compiling Acroban costs about as much as one rollout (50-100 ms): a worker would compile it
    again each iteration. The key holds everything compiling reads: the table, the options and the
    MJCF file's path, size and modification time."""
    assert table.mjcf is not None
    st = os.stat(table.mjcf)
    key = (repr(table), repr(options), str(table.mjcf), st.st_size, st.st_mtime_ns)
    robot = _COMPILED.get(key)
    if robot is None:
        from .mjcf_build import compile_robot

        robot = compile_robot(table, options)
        _COMPILED[key] = robot
        while len(_COMPILED) > _COMPILED_KEEP:
            _COMPILED.popitem(last=False)
    else:
        _COMPILED.move_to_end(key)
    return robot


def raw_option(options: Any, key: str) -> Any:
    """The option ``key`` of the raw options (a mapping or an options instance), None when absent:
    what must be known before the options class is (the table, the task)."""
    if dataclasses.is_dataclass(options) and not isinstance(options, type):
        return getattr(options, key, None)
    if isinstance(options, Mapping):
        return options.get(key)
    return None


@oracles.register("mjcf")
class MjcfOracle(MujocoOracle):
    """Any MJCF robot with a joint table (option joints=PATH/joints.toml): its table's primitive in MuJoCo."""

    name = "mjcf"
    own_options = (TableOption,)

    def _load_table(self, options: Any) -> JointTable:
        joints = str(raw_option(options, "joints") or "")
        if not joints:
            raise ConfigError("oracle 'mjcf' option 'joints'", "is required: the joint table (TOML) of the robot",
                              "joints=PATH/joints.toml")
        return JointTable.from_toml(Path(os.path.expanduser(joints)))
