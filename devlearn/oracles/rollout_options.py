"""The rollout's options, common to every MuJoCo oracle whatever its task and attachments.

Rules, each with its reason (measurements behind the numbers: ``benchmarks/results/rollout_options.md``):

* ``t_end = 9`` s: the paper's rollout.
* ``ramp_time = 0.5`` s: targets blend from the initial posture into the CPG with a smoothstep, so
  no servo starts with a jump at full torque.
* ``servo_rate = 100`` Hz: servo targets held between updates, as serial-bus servos are commanded;
  ``None`` updates them every physics step.
* ``control_rate = 50`` Hz: how often hooks (the trolley) update their commands; every update is a
  synchronisation point of MuJoCo's batch threads. A task's failure is found at the physics step
  whatever it is.
* ``threads = 0``: all CPUs in the main process, 1 in a worker of the loop's pool; results are
  bit-identical for any thread count.
* ``timestep``: overrides the MJCF's (None: the model's own); ``max_block = 64`` candidates are
  stepped together at most (their targets are held in memory).
* ``backend = "cpu"``: MuJoCo's own ``mujoco.batch`` steps a block, the reference; ``"mjx"`` steps
  it in lockstep on a JAX device (:mod:`devlearn.oracles.mjx`; optional, ``pip install
  'devlearn[mjx]'``), in float32 unless JAX's x64 is on, so its records are close to, never equal
  to, the CPU's: the option is part of the oracle's options, so a campaign cannot mix the two. A
  GPU wants blocks of thousands: raise ``max_block`` with it.
* ``mjx_scoring = "auto"``: on MJX, where the scores are reduced. ``"device"``: in the program
  (:mod:`devlearn.oracles.mjx.scoring`), a few numbers per world come back instead of every step's
  sensors (0.52 MB per Acroban rollout); the walk, with the trolley or nothing, has the port.
  ``"trace"``: every step's sensors come back and the robot's own hooks score them on the host,
  the reference, for debugging. ``"auto"``: ``"device"`` where the robot has the port, else
  ``"trace"``. The two agree to float32 summation (``tests/test_mjx_backend.py``).
* ``mjx_iterations``, ``mjx_ls_iterations``, ``mjx_tolerance``: MJX's solver settings for a batch
  (None: :data:`MJX_SOLVER`, 6, 6 and 1e-6, where the model's own, the CPU's, are 50, 20 and
  1e-8). Under ``vmap`` a block pays for its slowest world's Newton iterations and for every
  line-search step of each, so fewer of both and a tolerance float32 can resolve are cheaper.
  ``benchmarks/mjx_solver.py`` chose the default by the rule its docstring fixed before it ran:
  the cheapest setting whose distance differences against the CPU oracle stay within 1.25 times
  the model's settings', read at the paper's 9 s rollouts, at 0.74 of the model's time on JAX's
  CPU (``benchmarks/results/gpu.md``; 4, 4 and 1e-5, the cheapest at 1.5 s, fails it at 9 s). MJX
  only: set with ``backend="cpu"`` they are refused, one line.
* ``mjx_max_contacts``, ``mjx_max_geom_pairs``: MJX's contact slots, its MJCF numerics
  ``max_contact_points`` (the slots of each contact dimension: the deepest candidates are kept) and
  ``max_geom_pairs`` (the geom pairs each collision function tests, the nearest first; planes and
  height fields are never culled). MJX reserves a slot for every candidate contact of every pair
  that may collide (Acroban: 49, of which about 7 touch) and the solver pays for every slot's
  constraint rows in every world. None: the model's own numerics (Acroban's MJCF keeps 16), or,
  without them, MJX's every candidate; a value at or above the candidates' count keeps them all.
  ``benchmarks/mjx_contacts.py`` counts the contacts Acroban's gaits touch with, the diagnostic
  Acroban's cap was chosen by (``benchmarks/results/gpu.md``, "Contact slots"). MJX only, as the
  solver's settings.

Which task scores the rollout and which primitive drives the joints are options of the run too
(:class:`RobotChoice`), over the joint table's ``[task]`` and ``[primitive]``.

A MuJoCo oracle's options are these, that choice, its rollout noise's (:mod:`devlearn.oracles.noise`:
off by default), its task's (:mod:`devlearn.tasks`: the walk's ``fall_fraction`` and ``settle_time``) and
each attachment's (:mod:`devlearn.attachments`: the trolley's), composed into one flat class by
:func:`devlearn.options.compose_options`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

from ..options import Range

# MJX's solver settings when the options leave them unset (benchmarks/results/gpu.md, "The solver")
MJX_SOLVER: dict[str, float] = {"iterations": 6, "ls_iterations": 6, "tolerance": 1e-6}
# the options that set MJX alone, refused on the CPU backend, and what each sets
MJX_ONLY: dict[str, str] = {"mjx_iterations": "MJX's solver", "mjx_ls_iterations": "MJX's solver",
                            "mjx_tolerance": "MJX's solver", "mjx_max_contacts": "MJX's contact slots",
                            "mjx_max_geom_pairs": "MJX's contact slots"}


@dataclass(frozen=True)
class RolloutOptions:
    """Options of every MuJoCo oracle (see the module docstring)."""

    t_end: Annotated[float, Range(gt=0, note="s")] = 9.0
    ramp_time: Annotated[float, Range(ge=0, note="s")] = 0.5
    control_rate: Annotated[float, Range(gt=0, note="Hz")] = 50.0
    servo_rate: Annotated[float, Range(gt=0, note="Hz; none: every physics step")] | None = 100.0
    threads: Annotated[int, Range(ge=0, note="0: all CPUs")] = 0
    timestep: Annotated[float, Range(gt=0, note="s")] | None = None
    max_block: Annotated[int, Range(ge=1)] = 64
    backend: Literal["cpu", "mjx"] = "cpu"
    mjx_scoring: Literal["auto", "device", "trace"] = "auto"
    mjx_iterations: Annotated[int, Range(ge=1)] | None = None
    mjx_ls_iterations: Annotated[int, Range(ge=1)] | None = None
    mjx_tolerance: Annotated[float, Range(gt=0)] | None = None
    mjx_max_contacts: Annotated[int, Range(ge=1)] | None = None
    mjx_max_geom_pairs: Annotated[int, Range(ge=1)] | None = None

    def __post_init__(self) -> None:
        """MJX's solver and contact settings are refused on the CPU backend, where they would do nothing."""
        if self.backend != "mjx":
            given = [name for name in MJX_ONLY if getattr(self, name) is not None]
            if given:
                from ..errors import ConfigError

                raise ConfigError(f"oracle option '{given[0]}'", f"sets {MJX_ONLY[given[0]]}, but the backend is "
                                  f"{self.backend!r}", "backend='mjx' with it, or leave it unset")

    @property
    def mjx_contacts(self) -> dict[str, int]:
        """The MJCF numerics of MJX's contact slots that the options set (``max_contact_points``,
        ``max_geom_pairs``), added to the model when the robot is compiled; none on the CPU backend."""
        if self.backend != "mjx":
            return {}
        given = {"max_contact_points": self.mjx_max_contacts, "max_geom_pairs": self.mjx_max_geom_pairs}
        return {k: v for k, v in given.items() if v is not None}

    @property
    def mjx_solver(self) -> dict[str, float]:
        """The solver settings MJX's program overrides in the model's
        (:class:`~devlearn.oracles.mjx.device.DeviceProgram`): those given, :data:`MJX_SOLVER` for
        the others; none on the CPU backend."""
        if self.backend != "mjx":
            return {}
        given = {"iterations": self.mjx_iterations, "ls_iterations": self.mjx_ls_iterations,
                 "tolerance": self.mjx_tolerance}
        return {**MJX_SOLVER, **{k: v for k, v in given.items() if v is not None}}


    def control_steps(self, timestep: float) -> int:
        """Physics steps between two updates of the hooks' commands (at least 1)."""
        return max(1, int(round(1.0 / (self.control_rate * timestep))))


@dataclass(frozen=True)
class TableOption:
    """``joints``: the joint table (TOML) whose ``[model] mjcf`` names the MJCF file (the ``mjcf``
    oracle's, required)."""

    joints: str = ""


@dataclass(frozen=True)
class RobotChoice:
    """The task and the primitive of a run, over the joint table's, as the ``arm`` oracle chooses its
    primitive: a per-run option wins over the table, and the records' options say what ran.

    * ``task``: a task's registry name (None: the table's ``[task]``, default ``walk-forward``).
      Its options join the oracle's as ``key=value``; the table's ``[task]`` defaults are kept when
      it names the same task, dropped when another (they are that task's).
    * ``primitive``: a primitive's registry name (None: the table's ``[primitive]``);
      ``primitive_options``: its options, a table (``{frequency = 2}``), merged over the table's
      when the primitive is the table's and ``primitive`` is None, replacing them when ``primitive``
      names one; an unknown key is one line naming the primitive.
    * ``curve``: the Bézier CPG's ``curve``, kept as a run option because campaign files and run
      manifests name it there; routed to the primitive (over ``primitive_options``), refused with
      another primitive, where it would be silently ignored.

    Once built, an oracle records the task and primitive that ran and all of the primitive's options
    here (``curve`` then None), so that its options rebuild the same oracle."""

    task: str | None = None
    primitive: str | None = None
    primitive_options: dict[str, Any] = field(default_factory=dict)
    curve: Literal["bezier", "spline"] | None = None
