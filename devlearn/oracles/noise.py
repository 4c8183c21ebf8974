"""Rollout noise: a MuJoCo rollout under perturbation, drawn from the evaluation's own seed.

A learned gait's distance is chaotic in its parameters, so the best of a run is partly its luckiest
rollout; these options roll a candidate out under perturbation, to learn under noise or to
evaluate a result again K times with K seeds. All default to 0, off: then nothing is drawn and
every record is what it was without them, bit for bit.

* ``init_qpos_noise`` (rad; m for a slide joint) and ``init_qvel_noise`` (rad/s): each joint of the
  joint table (the servo-driven ones) starts at its initial angle plus a uniform draw in
  ``[-s, s]``, clipped to the table's range (widened to hold the initial angle), and with a
  velocity drawn in ``[-s, s]``, as Gymnasium's MuJoCo envs perturb a reset with
  ``reset_noise_scale``. The root's orientation and the trolley keep the initial state. The start
  is then made one the robot could be in (:class:`Settle`): the robot is raised by how much deeper
  it starts in the floor than before, and the passive joints (Acroban's arms) take the posture, and
  the velocity, that keep the hands on the handle. They are not perturbed themselves: a passive
  arm's posture is what the grip holds.
* ``friction_scale_noise`` s: one factor per rollout, uniform in ``[1 - s, 1 + s]``, multiplies
  the friction of every geom and contact pair. One factor, not one per geom: what changes from a
  floor to another is the ground's surface, and a contact takes the larger of its two geoms'
  frictions (Acroban's contacts are explicit pairs, which carry their own), so one factor scales
  every contact by it.
* ``mass_scale_noise`` s: each body of the robot (the root body's subtree, not the trolley) has its
  own factor, uniform in ``[1 - s, 1 + s]``, scaling its mass and its inertia (the same shape,
  another density), and the constants MuJoCo derives from them follow (``mj_setConst``). One
  factor per body, not one per robot: a link's mass is what a model gets wrong link by link, and a
  single factor would only weigh the whole robot against its servos, leaving its balance (the
  CoM) where it was. Metrics that divide by the robot's weight (the cost of transport, the
  handle's support) keep the nominal weight, so that they compare across rollouts.
* ``target_noise`` (rad): a Gaussian draw of that standard deviation added to each servo's target
  at each servo update (``servo_rate``), held with the target; every servo, frozen ones included
  (a servo's error does not know the maturation clock). It is not clipped: the actuator's
  ``ctrlrange``, where the model has one, clips it as it clips any command.

Ranges: ``init_qpos_noise`` and ``target_noise`` at most pi (beyond half a turn an angle is no
longer near the one commanded), ``init_qvel_noise`` at most 50 rad/s (the Gymnasium env's bound on
joint speeds, about four times the fastest seen: beyond it a start is a blow, not a perturbation),
the scale noises below 1 (a factor of 0 or less is no mass, no friction).

Keyed by the evaluation: each kind of noise of a row comes from its own child of that row's
``SeedSequence`` (:func:`devlearn.seeding.rollout_noise_rng`), so one seed always gives the same
rollout and two seeds two rollouts, whatever the batch, the block, the threads or the workers; a
kind turned on or off does not change another kind's draws, and a scale changes a draw's size,
not its direction.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, ClassVar

import numpy as np

from ..options import Range, check_ranges
from ..seeding import rollout_noise_rng

if TYPE_CHECKING:  # mujoco is imported when a robot is compiled, not when the options are composed
    import mujoco

    from .stepping import Start

# the stream of each kind of noise under an evaluation's key (devlearn.seeding.rollout_noise_rng)
QPOS, QVEL, FRICTION, MASS, TARGET = range(5)
MAX_ANGLE = math.pi  # rad: init_qpos_noise and target_noise
MAX_SPEED = 50.0  # rad/s: init_qvel_noise


@dataclass(frozen=True)
class NoiseOptions:
    """The rollout noise of a MuJoCo oracle (see the module docstring); every one 0, off, by default."""

    init_qpos_noise: Annotated[float, Range(ge=0, le=MAX_ANGLE, note="rad")] = 0.0
    init_qvel_noise: Annotated[float, Range(ge=0, le=MAX_SPEED, note="rad/s")] = 0.0
    friction_scale_noise: Annotated[float, Range(ge=0, lt=1, note="a factor in [1 - s, 1 + s] must stay > 0")] = 0.0
    mass_scale_noise: Annotated[float, Range(ge=0, lt=1, note="a factor in [1 - s, 1 + s] must stay > 0")] = 0.0
    target_noise: Annotated[float, Range(ge=0, le=MAX_ANGLE, note="rad")] = 0.0

    @property
    def active(self) -> tuple[str, ...]:
        """The names of the noises that are on."""
        return tuple(f.name for f in dataclasses.fields(self) if getattr(self, f.name) > 0)

    @property
    def on(self) -> bool:
        """Whether any noise is on (else nothing is drawn)."""
        return bool(self.active)

    @property
    def at_start(self) -> bool:
        """Whether a noise changes the model or the initial state (all but ``target_noise``)."""
        return (self.init_qpos_noise > 0 or self.init_qvel_noise > 0 or self.friction_scale_noise > 0
                or self.mass_scale_noise > 0)


@dataclass(frozen=True, eq=False)
class RolloutNoise:
    """:class:`NoiseOptions` bound to one compiled robot: what they perturb, and its nominal values."""

    options: NoiseOptions
    qpos_adr: np.ndarray  # (J,) qpos address of each table joint
    dof_adr: np.ndarray  # (J,) dof address of each table joint
    low: np.ndarray  # (J,) the table's range, widened to hold the initial angle
    high: np.ndarray
    qpos_init: np.ndarray  # (nq,) the initial state (qpos0 or the keyframe's)
    qvel_init: np.ndarray  # (nv,)
    bodies: np.ndarray  # the robot's bodies (the root's subtree)
    nominal: dict[str, np.ndarray]  # the model's friction, masses and inertias
    settle: Settle  # how a perturbed start is made consistent with the floor and the grips

    @classmethod
    def bind(cls, options: NoiseOptions, model: mujoco.MjModel, joints: Sequence[str], low: np.ndarray,
             high: np.ndarray, root: str, keyframe: int) -> RolloutNoise:
        """The noise of ``model`` whose table joints are ``joints`` (ranges ``low``, ``high``) and
        whose robot is the subtree of body ``root``, starting from ``keyframe`` (-1: qpos0)."""
        qpos_adr = np.array([model.jnt_qposadr[model.joint(n).id] for n in joints], dtype=int)
        dof_adr = np.array([model.jnt_dofadr[model.joint(n).id] for n in joints], dtype=int)
        qpos_init = (model.key_qpos[keyframe] if keyframe >= 0 else model.qpos0).copy()
        qvel_init = model.key_qvel[keyframe].copy() if keyframe >= 0 else np.zeros(model.nv)
        q = qpos_init[qpos_adr]
        root_id = model.body(root).id
        bodies = np.array([b for b in range(model.nbody) if _descends(model, b, root_id)], dtype=int)
        nominal = {name: getattr(model, name).copy() for name in ("geom_friction", "pair_friction", "body_mass",
                                                                    "body_inertia")}
        settle = Settle.bind(model, bodies, root_id, {model.joint(n).id for n in joints}, qpos_init, qvel_init)
        return cls(options, qpos_adr, dof_adr, np.minimum(low, q), np.maximum(high, q), qpos_init, qvel_init,
                   bodies, nominal, settle)

    def with_options(self, options: NoiseOptions) -> RolloutNoise:
        """This noise at other scales, each checked against its declared range."""
        check_ranges(options, "rollout noise")
        return dataclasses.replace(self, options=options)

    @property
    def on(self) -> bool:
        return self.options.on

    def start(self, seeds: Sequence[np.random.SeedSequence]) -> Start | None:
        """The model values and initial states of a block of rows, one seed each (None when no
        noise perturbs the start)."""
        from .stepping import Start

        o = self.options
        if not o.at_start:
            return None
        n, j = len(seeds), len(self.qpos_adr)
        model: dict[str, np.ndarray] = {}
        qpos = qvel = None
        if o.init_qpos_noise > 0:
            qpos = np.repeat(self.qpos_init[None], n, axis=0)
            for i, seed in enumerate(seeds):
                dq = o.init_qpos_noise * rollout_noise_rng(seed, QPOS).uniform(-1.0, 1.0, j)
                qpos[i, self.qpos_adr] = np.clip(self.qpos_init[self.qpos_adr] + dq, self.low, self.high)
        if o.init_qvel_noise > 0:
            qvel = np.repeat(self.qvel_init[None], n, axis=0)
            for i, seed in enumerate(seeds):
                qvel[i, self.dof_adr] += o.init_qvel_noise * rollout_noise_rng(seed, QVEL).uniform(-1.0, 1.0, j)
        if qpos is not None or qvel is not None:  # the state the hooks start from is a settled one
            moved = qpos is not None
            qpos = np.repeat(self.qpos_init[None], n, axis=0) if qpos is None else qpos
            qvel = np.repeat(self.qvel_init[None], n, axis=0) if qvel is None else qvel
            for i in range(n):
                self.settle.apply(qpos[i], qvel[i], moved)
        if o.friction_scale_noise > 0:
            f = np.array([1.0 + o.friction_scale_noise * rollout_noise_rng(seed, FRICTION).uniform(-1.0, 1.0)
                          for seed in seeds])
            for name in ("geom_friction", "pair_friction"):
                if self.nominal[name].size:
                    model[name] = self.nominal[name][None] * f[:, None, None]
        if o.mass_scale_noise > 0:
            mass = np.repeat(self.nominal["body_mass"][None], n, axis=0)
            inertia = np.repeat(self.nominal["body_inertia"][None], n, axis=0)
            for i, seed in enumerate(seeds):
                f = 1.0 + o.mass_scale_noise * rollout_noise_rng(seed, MASS).uniform(-1.0, 1.0, len(self.bodies))
                mass[i, self.bodies] *= f
                inertia[i, self.bodies] *= f[:, None]
            model["body_mass"], model["body_inertia"] = mass, inertia
        return Start(model, qpos, qvel)

    def target_rng(self, seed: np.random.SeedSequence) -> np.random.Generator:
        """The stream of one row's servo target noise, drawn one servo update (J values) after another."""
        return rollout_noise_rng(seed, TARGET)

    def target_draw(self, rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
        """The next servo target noise (rad) of ``shape`` (updates, J) or (J,) from ``rng``: drawn
        update by update, so a block's (updates, J) and an env's J per step are the same numbers."""
        return self.options.target_noise * rng.standard_normal(shape)

    def targets(self, seeds: Sequence[np.random.SeedSequence], n_updates: int) -> np.ndarray | None:
        """(n, n_updates, J) servo target noise of a block of rows, one seed each (None when off)."""
        if not self.options.target_noise > 0:
            return None
        j = len(self.qpos_adr)
        return np.stack([self.target_draw(self.target_rng(seed), (n_updates, j)) for seed in seeds])


@dataclass(frozen=True, eq=False)
class Settle:
    """How a perturbed start is made one the robot could be in, for each of its two faults.

    * **The floor.** A perturbed leg moves its foot, into the floor or above it; the stiff contact
      would throw the robot out of a sole started in the floor. The root (a free joint) is raised by
      how much deeper the robot starts in what is not the robot than in the initial state; a foot
      above the floor stays there, and lands.
    * **The grips.** A perturbed trunk carries the shoulders, so the hands would start off the
      handle, a gap the solver closes with an impulse that pulls a hand harder than a grip bears.
      The passive joints (hinges and slides of the robot that no servo drives: Acroban's arms) take
      the posture that holds: a few Gauss-Newton steps on the active equalities' residual move
      them (least norm) until it is the initial state's, then their velocities are set so that the
      residual's velocity is too. A robot whose arms are servo-driven has no passive joint there,
      and starts with the gap."""

    model: mujoco.MjModel
    robot: np.ndarray  # (nbody,) bool: the robot's bodies
    root_z: int | None  # qpos address of the root's height (its free joint), None for a fixed base
    depth0: float  # m: the deepest the robot is in the rest of the world in the initial state
    passive_qpos: np.ndarray  # qpos address of each passive joint (empty: no equality to hold)
    passive_dof: np.ndarray  # its dof address
    pos0: np.ndarray  # the active equalities' residual in the initial state
    vel0: np.ndarray  # and its velocity

    ITERATIONS: ClassVar[int] = 20
    TOLERANCE: ClassVar[float] = 1e-12  # of the residual (m for a connect)

    @classmethod
    def bind(cls, model: mujoco.MjModel, bodies: np.ndarray, root: int, driven: set[int], qpos: np.ndarray,
             qvel: np.ndarray) -> Settle:
        """The settling of ``model``'s robot (``bodies``, root body ``root``, table joints
        ``driven``) around the initial state ``qpos``, ``qvel``."""
        import mujoco

        robot = np.zeros(model.nbody, dtype=bool)
        robot[bodies] = True
        free = [j for j in range(model.njnt) if int(model.jnt_bodyid[j]) == root
                and int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE)]
        root_z = int(model.jnt_qposadr[free[0]]) + 2 if free else None
        hinge_slide = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        passive = [j for j in range(model.njnt) if j not in driven and int(model.jnt_type[j]) in hinge_slide
                   and robot[int(model.jnt_bodyid[j])]]
        settle = cls(model, robot, root_z, 0.0, np.array([model.jnt_qposadr[j] for j in passive], dtype=int),
                     np.array([model.jnt_dofadr[j] for j in passive], dtype=int), np.zeros(0), np.zeros(0))
        depth, pos, jac = settle._probe(qpos, mujoco.MjData(model))
        if not (len(pos) and np.abs(jac[:, settle.passive_dof]).max(initial=0.0) > 0):  # no equality to hold
            return dataclasses.replace(settle, depth0=depth, passive_qpos=np.zeros(0, int),
                                       passive_dof=np.zeros(0, int))
        return dataclasses.replace(settle, depth0=depth, pos0=pos, vel0=jac @ qvel)

    def _probe(self, qpos: np.ndarray, d: mujoco.MjData) -> tuple[float, np.ndarray, np.ndarray]:
        """At ``qpos`` (computed in the scratch ``d``): the robot's deepest penetration into the rest
        of the world (m, >= 0), the active equalities' residual (rows,) and its Jacobian (rows, nv)."""
        import mujoco

        m = self.model
        mujoco.mj_resetData(m, d)
        d.qpos[:] = qpos
        mujoco.mj_fwdPosition(m, d)
        contact = d.contact
        across = self.robot[m.geom_bodyid[contact.geom1]] != self.robot[m.geom_bodyid[contact.geom2]]
        depth = max(0.0, -float(contact.dist[across].min(initial=0.0)))
        rows = np.flatnonzero(d.efc_type == int(mujoco.mjtConstraint.mjCNSTR_EQUALITY))
        if mujoco.mj_isSparse(m):
            jac = np.zeros((d.nefc, m.nv))
            mujoco.mju_sparse2dense(jac, d.efc_J, d.efc_J_rownnz, d.efc_J_rowadr, d.efc_J_colind)
        else:
            jac = d.efc_J.reshape(d.nefc, m.nv)
        return depth, d.efc_pos[rows].copy(), jac[rows].copy()

    def apply(self, qpos: np.ndarray, qvel: np.ndarray, moved: bool) -> None:
        """Settle a start ``qpos`` (nq,), ``qvel`` (nv,) in place; ``moved``: its posture was perturbed."""
        import mujoco

        d = mujoco.MjData(self.model)  # scratch: settling reads nothing but qpos
        if moved and self.root_z is not None:
            depth = self._probe(qpos, d)[0]
            qpos[self.root_z] += max(0.0, depth - self.depth0)
        if not len(self.passive_dof):
            return
        for _ in range(self.ITERATIONS if moved else 1):
            _, pos, jac = self._probe(qpos, d)
            if len(pos) != len(self.pos0):  # other equalities are active: nothing to hold to
                return
            r = pos - self.pos0
            if not moved or np.abs(r).max(initial=0.0) <= self.TOLERANCE:
                break
            qpos[self.passive_qpos] += np.linalg.lstsq(jac[:, self.passive_dof], -r, rcond=None)[0]
        rv = jac @ qvel - self.vel0
        qvel[self.passive_dof] += np.linalg.lstsq(jac[:, self.passive_dof], -rv, rcond=None)[0]


def _descends(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    """Whether ``body`` is ``ancestor`` or one of its descendants."""
    while body != ancestor and body != 0:
        body = int(model.body_parentid[body])
    return body == ancestor
