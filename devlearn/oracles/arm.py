"""The ``arm`` oracle: a planar kinematic arm reaching a target (Stulp & Oudeyer, ICDL 2012 and
Developmental Science 2017), evaluated by forward kinematics alone.

A candidate is the parameters of a motor primitive per joint (the joint table's ``[primitive]``,
by default a DMP; option ``primitive`` overrides it). The primitive's joint angles, sampled every
``dt`` over ``horizon`` seconds, go through forward kinematics::

    phi_j(t) = q_1(t) + ... + q_j(t),   ee(t) = sum_j l_j (cos phi_j(t), sin phi_j(t))

from a shoulder at the origin; the cost is :func:`~devlearn.oracles.reach_cost.reach_cost` (the
squared distance to ``target`` at the end, or at ``via_time``, plus the acceleration term). The
loop maximises ``fitness = -cost``; ``metrics`` hold ``cost``, ``distance`` (to the target at the
reach, in arm lengths), ``acceleration`` and ``failure_joint`` (the joint that left its range; "" when none).

Morphology (option ``morphology``), the link lengths summing to 1 so that the arm's length is the
unit of distance:

* ``human`` (default): lengths decreasing proximo-distally in the ratio ``link_ratio`` = 0.6 per
  link (the ICDL 2012 arm's code);
* ``uniform``: equal links;
* ``reversed``: ``human`` read hand to shoulder.

``link_lengths`` sets them explicitly (normalised to sum 1), e.g. the 2017 study's six-link human
proportions ``[1.5, 1.25, 0.4, 0.15, 0.15, 0.1]`` (:data:`HUMAN6`).

Joint count (option ``n_joints``): None keeps the joint table's (10 for ``models/arm/joints.toml``);
``n`` keeps its first ``n`` joints, shoulder first, and adds copies of its last joint beyond it
(``jointNN``, one release group each), so that any arm can be run on one table. The 2017 study's
arms have 6 links (``maturationoptimization.m`` at bb8357c, line 26; ``main_maturation.m``, line 31).

The 2017 code's three arms (``tasks/multidofviapoint/arm/getlinklengths.m`` at bb8357c, lines 46-72,
called with arm length 1 by ``main_maturation.m``, lines 32-39): :data:`HUMAN6`, equidistant, and
the human arm inverted; :func:`arm_of` names them ``human6``, ``uniform6`` and ``inverted6``.

The limit term (option ``limit_weight``, default 0: devlearn's earlier cost, unchanged to the bit)
is the code's ``costs_lim``: see :mod:`devlearn.oracles.reach_cost`; the code's weight is 1.

Failure rule (the papers have none; devlearn needs one so that a search cannot win by an
impossible posture): with ``joint_limits="fail"`` (default) a movement whose angle leaves the joint
table's range at any sample fails, ``"left its range"``, its first such joint in ``failure_joint``; its
fitness is still minus its cost, so the loss policy ranks it behind every movement that stayed in
range. ``joint_limits="ignore"`` is the papers' arm, whose joints have no limit. ``fitness_scale`` is the cost of
the arm at rest: the default fall penalty is then five times what not moving costs, so a failed
reach never beats staying still.

Defaults: ``target`` (0.5, 0.5) is the ICDL 2012 via-point (inside the reach of every morphology);
``horizon`` 0.6 s and ``dt`` 20 ms are the published code's (a 0.5 s movement, observed 0.1 s
longer so that a reach must be held, not swept through).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np

from ..errors import ConfigError
from ..evaluation import Evaluation, Status
from ..joints import JointTable, models_dir
from ..maturation import ParameterLayout
from ..memory import check_arrays
from ..options import Range, options_as_dict
from ..primitives import build_primitive, choose_primitive, refuse_primitive_keys
from ..registry import oracles
from ..score import ScoreReading
from .base import Oracle
from .reach_cost import reach_cost

Morphology = Literal["human", "uniform", "reversed"]
LEFT_RANGE = "left its range"  # the arm's failure: a joint's angle beyond the joint table's range
HUMAN6 = (1.5, 1.25, 0.4, 0.15, 0.15, 0.1)  # getlinklengths.m at bb8357c, line 61: relative human link lengths
ARMS_2017 = {"human6": HUMAN6, "uniform6": (1.0,) * 6, "inverted6": HUMAN6[::-1]}  # getlinklengths.m, lines 46-72


@dataclass(frozen=True)
class ArmOptions:
    """Options of ``arm`` (see the module docstring)."""

    joints: str | None = None  # a joint table (TOML); None: models/arm/joints.toml
    morphology: Morphology = "human"
    link_ratio: Annotated[float, Range(gt=0)] = 0.6
    link_lengths: tuple[Annotated[float, Range(gt=0)], ...] | None = None
    primitive: str | None = None  # None: the joint table's [primitive]
    primitive_options: dict[str, Any] = field(default_factory=dict)  # replace the table's when primitive is set
    target: tuple[float, float] = (0.5, 0.5)
    via_time: float | None = None  # s; None: the end of the horizon
    horizon: Annotated[float, Range(gt=0, note="s")] = 0.6
    dt: Annotated[float, Range(gt=0, note="s")] = 0.02
    distance_weight: Annotated[float, Range(ge=0)] = 100.0
    acceleration_weight: Annotated[float, Range(ge=0)] = 1e-5
    joint_limits: Literal["fail", "ignore"] = "fail"
    # the code's costs_lim weight is 1 (reach_cost's docstring); 0: not computed
    limit_weight: Annotated[float, Range(ge=0)] = 0.0
    # None: the joint table's; else its first n joints, extended by its last
    n_joints: Annotated[int, Range(ge=1)] | None = None

    def __post_init__(self) -> None:  # each number's own range is declared on its field, checked by name first
        if len(self.target) != 2 or not all(math.isfinite(v) for v in self.target):
            raise ValueError(f"target must be two finite numbers (x, y), got {self.target}")
        if not self.dt < self.horizon:
            raise ValueError(f"dt must be shorter than the horizon ({self.horizon:g} s), got dt = {self.dt:g} s: a "
                             "movement needs samples to compare")
        if self.via_time is not None and not (0 <= self.via_time <= self.horizon):
            raise ValueError(f"via_time must lie in [0, horizon = {self.horizon}], got {self.via_time}")
        if self.link_lengths is not None and not self.link_lengths:
            raise ValueError("link_lengths must list one length per link, got none")


BYTES_PER_SAMPLE_JOINT = 80  # a candidate's arrays per sample and joint: angles, kinematics, cost (measured 67 B)


def link_lengths(n_joints: int, morphology: str = "human", ratio: float = 0.6) -> np.ndarray:
    """The (J,) link lengths of a morphology (module docstring), summing to 1."""
    if morphology == "uniform":
        raw = np.ones(n_joints)
    elif morphology in ("human", "reversed"):
        raw = ratio ** np.arange(1, n_joints + 1, dtype=float)
        if morphology == "reversed":
            raw = raw[::-1]
    else:
        raise ConfigError("arm morphology", f"unknown morphology {morphology!r}", ["human", "uniform", "reversed"])
    return raw / raw.sum()


def arm_of(name: str) -> tuple[float, ...]:
    """The relative link lengths of a named 2017 arm (``human6``, ``uniform6``, ``inverted6``)."""
    if name not in ARMS_2017:
        raise ConfigError("arm", f"unknown arm {name!r}", sorted(ARMS_2017))
    return ARMS_2017[name]


def target_grid(reach: float = 1.0) -> np.ndarray:
    """(20, 2) the 2017 code's targets: x in 0:0.2:1, y in 0.2:0.2:1, those within ``reach`` of the
    shoulder, x-major (``main_maturation.m`` at bb8357c, lines 43-56). The test is on integer
    multiples of 0.2, so that the points on the circle, (0, 1), (0.6, 0.8) and (0.8, 0.6), do not
    hang on round-off; in doubles the code's test keeps them too (checked): 20 targets."""
    pts = [(0.2 * i, 0.2 * j) for i in range(6) for j in range(1, 6) if (i * i + j * j) * 0.04 <= reach**2 + 1e-12]
    return np.array(pts)


def _table_of(table: JointTable, n: int) -> JointTable:
    """The first ``n`` joints of ``table``, extended by copies of its last joint (module docstring)."""
    if n <= len(table):
        return dataclasses.replace(table, joints=table.joints[:n])
    last = table.joints[-1]
    extra = tuple(dataclasses.replace(last, name=f"joint{k:02d}", group=last.group + k - len(table))
                  for k in range(len(table) + 1, n + 1))
    return dataclasses.replace(table, joints=table.joints + extra)


def forward_kinematics(q: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """(..., J+1, 2) the shoulder, every joint after it and the end effector, for angles (..., J)."""
    phi = np.cumsum(np.asarray(q, dtype=float), axis=-1)
    steps = np.stack([np.cos(phi), np.sin(phi)], axis=-1) * np.asarray(lengths)[:, None]
    zero = np.zeros((*steps.shape[:-2], 1, 2))
    return np.concatenate([zero, np.cumsum(steps, axis=-2)], axis=-2)


@oracles.register("arm")
class ArmOracle(Oracle):
    """A planar kinematic arm reaching a target (Stulp & Oudeyer 2012, 2017); fitness = -reach cost."""

    Options = ArmOptions
    name = "arm"
    fitness_unit = ""  # the cost mixes a squared distance (in arm lengths) and an acceleration term
    score_name = "minus the reach cost"
    failure = LEFT_RANGE
    default_schedule = "linear"  # the gradient clock reads a slope in body sizes; the arm's cost has none
    reading = ScoreReading("reach cost", negated=True)  # lines print the cost itself, lower being better

    def __init__(self, options=None):
        own = {f.name for f in dataclasses.fields(ArmOptions)}
        if isinstance(options, Mapping) and {str(k).replace("-", "_") for k in options} - own:
            # a key the arm would refuse: a primitive's is said where it goes (its table is read for its primitive)
            joints = options.get("joints")
            table = JointTable.from_toml(Path(str(joints)) if joints else models_dir() / "arm" / "joints.toml")
            refuse_primitive_keys(options, own, table, "oracle 'arm'")
        super().__init__(options)
        o = self.options
        path = Path(o.joints) if o.joints else models_dir() / "arm" / "joints.toml"
        self.table = JointTable.from_toml(path)
        if o.n_joints is not None:
            self.table = _table_of(self.table, o.n_joints)
        J = len(self.table)
        if o.link_lengths is not None:
            if len(o.link_lengths) != J:
                raise ConfigError("oracle 'arm' option 'link_lengths'", f"has {len(o.link_lengths)} values, "
                                  f"the joint table {J} joints")
            with np.errstate(over="ignore", invalid="ignore"):
                self.lengths = np.asarray(o.link_lengths, dtype=float) / float(np.sum(o.link_lengths))
            where = "oracle 'arm' option 'link_lengths'"
        else:
            with np.errstate(over="ignore", invalid="ignore", under="ignore"):
                self.lengths = link_lengths(J, o.morphology, o.link_ratio)
            where = "oracle 'arm' option 'link_ratio'"
        if not np.all(np.isfinite(self.lengths) & (self.lengths > 0)):
            raise ConfigError(where, f"the link lengths it gives overflow or vanish in floating point ({J} links, "
                              "normalised to sum 1)", "values whose sum (and, for link_ratio, whose power "
                              f"link_ratio ** {J}) is a finite, positive number")
        self.n_samples = int(round(o.horizon / o.dt)) + 1
        check_arrays("oracle 'arm' options 'horizon' and 'dt'", f"horizon = {o.horizon:g} s at dt = {o.dt:g} s "
                     f"asks {self.n_samples:,} samples a movement", self.n_samples * (8 + BYTES_PER_SAMPLE_JOINT * J),
                     "a horizon / dt of fewer samples (the published arm: 0.6 s / 0.02 s)")
        name, primitive_options = choose_primitive(self.table, o.primitive, o.primitive_options)
        self.primitive = build_primitive(name, self.table, primitive_options)
        # what ran, recorded (as the MuJoCo oracles record theirs): the primitive and all its options
        self.options = dataclasses.replace(o, primitive=name,
                                           primitive_options=options_as_dict(self.primitive.options))
        self._layout = ParameterLayout(self.table, primitive=self.primitive)
        n = self.n_samples - 1
        self.times = o.dt * np.arange(n + 1)
        self.via_index = n if o.via_time is None else int(round(o.via_time / o.dt))
        self._rest_cost = float(self.costs(self._layout.neutral()[None, :]).cost[0])

    @property
    def layout(self) -> ParameterLayout:
        return self._layout

    @property
    def fitness_scale(self) -> float:
        """The cost of the arm at rest (module docstring), at least 1e-6."""
        return max(self._rest_cost, 1e-6)

    @property
    def metric_names(self) -> tuple[str, ...]:
        limit = ("limit",) if self.options.limit_weight else ()  # only when charged: earlier records keep their columns
        return ("cost", "distance", "acceleration", *limit, "failure_joint")

    @property
    def bytes_per_candidate(self) -> float:
        """A movement's arrays: its angles, kinematics and cost terms at every sample."""
        return float(self.n_samples * BYTES_PER_SAMPLE_JOINT * len(self.table))

    def trajectories(self, params: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles (n, S, J) and end effector (n, S, 2) of a batch."""
        q = self.primitive.targets(params, self.times)
        return q, forward_kinematics(q, self.lengths)[..., -1, :]

    def end_effector_variance(self, mean: np.ndarray, variances: np.ndarray, step: float = 1e-6) -> np.ndarray:
        """(J,) each joint's linearised contribution to the end effector's variance at the reach,
        ``trace(J_j Sigma_jj J_j^T)``, for a search distribution of ``mean`` (dim,) and per-parameter
        ``variances`` (dim,): ``J_j`` is the Jacobian of the end effector at ``via_time`` w.r.t.
        joint ``j``'s parameters at the mean, by central differences of ``step`` times each
        parameter's width; ``Sigma_jj`` is the diagonal of the distribution's covariance, since only
        the diagonal is reported (:meth:`~devlearn.optimizers.base.Optimizer.exploration_variances`).
        It says how far a joint's exploration moves the hand, which the parameter-space share cannot:
        the same variance moves the hand further through a long chain."""
        m = np.asarray(mean, dtype=float)
        var = np.asarray(variances, dtype=float)
        j = self.table
        h = step * np.maximum(self._layout.box(j.low, j.high).width, 1e-12)  # (dim,)
        probes = np.concatenate([m + np.diag(h), m - np.diag(h)])  # (2 dim, dim)
        q = self.primitive.targets(probes, self.times)[:, self.via_index, :]  # the reach's angles only
        ee = forward_kinematics(q, self.lengths)[:, -1, :]  # (2 dim, 2)
        jac = (ee[: len(m)] - ee[len(m):]) / (2.0 * h[:, None])  # (dim, 2): d ee / d x_p
        per_param = var * (jac**2).sum(axis=1)
        return np.bincount(self._layout.joint_of_parameter(), weights=per_param, minlength=self._layout.n_joints)

    def costs(self, params: np.ndarray):
        q, ee = self.trajectories(params)
        o = self.options
        return reach_cost(ee, q, o.dt, np.asarray(o.target), via_index=self.via_index,
                          distance_weight=o.distance_weight, acceleration_weight=o.acceleration_weight,
                          limit_weight=o.limit_weight)

    def evaluate(self, params: np.ndarray, seeds: Sequence[np.random.SeedSequence]) -> list[Evaluation]:
        x = np.atleast_2d(self._layout.validate(params))
        if len(seeds) != len(x):
            raise ValueError(f"need one seed per candidate: {len(x)} candidates, {len(seeds)} seeds")
        q, ee = self.trajectories(x)
        o = self.options
        c = reach_cost(ee, q, o.dt, np.asarray(o.target), via_index=self.via_index,
                       distance_weight=o.distance_weight, acceleration_weight=o.acceleration_weight,
                       limit_weight=o.limit_weight)
        tol = 1e-9
        beyond = (q < self.table.low - tol) | (q > self.table.high + tol)  # (n, S, J)
        out = []
        for i in range(len(x)):
            limit = {} if c.limit is None else {"limit": float(c.limit[i])}
            metrics: dict[str, Any] = {"cost": float(c.cost[i]), "distance": float(c.distance[i]),
                                       "acceleration": float(c.acceleration[i]), **limit, "failure_joint": ""}
            if not np.isfinite(c.cost[i]):
                out.append(Evaluation(math.nan, Status.DIVERGED, o.horizon, {"error": "non-finite reach cost"}))
                continue
            status, failure = Status.OK, ""
            joints = np.flatnonzero(beyond[i].any(axis=0))
            if joints.size and o.joint_limits == "fail":
                status, failure = Status.FAILED, LEFT_RANGE
                metrics["failure_joint"] = self.table.names[joints[0]]
            out.append(Evaluation(-float(c.cost[i]), status, o.horizon, metrics, failure=failure))
        return out
