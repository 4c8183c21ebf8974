"""A fast analytic oracle over a joint table's parameter layout (Acroban's by default), with a fall region.

For tests, optimizer work and the loop -- no physics. Every joint ``j`` has an *ideal gait*: its 7
keypoints, normalised to ``u = (theta - neutral) / (side of the range)`` in [-1, 1], should follow
``u*_jk = a_j * sin(2 pi k / 7 + c_j)`` (trunk a = 0.15, legs a = 0.35; left and right legs in
antiphase), its period should be ``ideal_period`` and its phase the joint's ideal phase (0 for
trunk and left leg, 1/2 for the right leg). With ``e_j = mean_k (u_jk - u*_jk)^2``:

* shape   ``s_j = (exp(-e_j / (2 sigma^2)) - q0_j) / (1 - q0_j)``, 0 at neutral and 1 at the ideal
  (``q0_j`` its value at neutral), negative beyond: bad shapes walk backwards;
* timing  ``tau_j = exp(-((T_j - ideal_period)/0.5)^2) * (1 + cos 2 pi (phi_j - phi*_j)) / 2``;
* distance  ``d = max_distance * mean_j s_j tau_j``: every joint counts the same.

Fall region: the instability ``I = sqrt(sum_j v_j e_j / sum_j v_j)`` (``v_j`` = release group, so
tip joints destabilise most) exceeds ``fall_threshold``. ``I`` concentrates in 153 dimensions, so the
default threshold makes most of the whole space fall, as the paper saw without constraints, and
nothing near the neutral posture (rates per case: ``benchmarks/results/synthetic_oracle.md``). A fall happens at
``t_fall = t_end * (fall_threshold / I)^8`` and the body topples by up to ``topple`` m forwards or
backwards (the sign of the mean trunk pitch keypoint): *falling forward looks like progress*, as in
the physics, so the loss policy is exercised. Optional Gaussian ``noise`` (m) is drawn from the
candidate's seed. The function is deterministic given parameters and seed. Option ``joints`` names
another joint table (TOML); legs are the joints named ``l_*`` and ``r_*``, the trunk pitch the
other joints with ``pitch`` in their name.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import numpy as np

from ..evaluation import Evaluation, Status
from ..joints import JointTable, acroban_joints
from ..maturation import ParameterLayout
from ..options import Range
from ..primitives import KEYPOINTS, PERIOD, PHASE
from ..registry import oracles
from ..score import ScoreReading
from .base import Oracle


@dataclass(frozen=True)
class SyntheticOptions:
    t_end: Annotated[float, Range(gt=0)] = 9.0
    max_distance: Annotated[float, Range(gt=0)] = 0.5
    sigma: Annotated[float, Range(gt=0)] = 0.25
    ideal_period: Annotated[float, Range(gt=0)] = 1.0
    fall_threshold: Annotated[float, Range(gt=0)] = 0.6
    topple: Annotated[float, Range(ge=0)] = 0.2
    noise: Annotated[float, Range(ge=0)] = 0.0
    joints: str = ""  # a joint table (TOML); empty: Acroban's
    # m; the body size of the robot it stands in for (Acroban's CoM height)
    fitness_scale: Annotated[float, Range(gt=0)] = 0.381


@oracles.register("synthetic")
class SyntheticOracle(Oracle):
    """Analytic stand-in for Acroban (or another joint table's robot), with a fall region (no physics)."""

    Options = SyntheticOptions
    name = "synthetic"
    fitness_unit = "m"  # a distance, standing in for the walk
    failure = "fell"  # the word its records carry
    # lines read it as the walk it stands in for; its score_name stays "fitness", which names its exports
    reading = ScoreReading("distance walked", "m")
    options: SyntheticOptions

    def __init__(self, options=None):
        super().__init__(options)
        table = JointTable.from_toml(Path(self.options.joints).expanduser()) if self.options.joints else acroban_joints()
        self._layout = ParameterLayout(table)
        joints = self._layout.joints
        groups = joints.groups
        is_leg = np.array([n.startswith(("l_", "r_")) for n in joints.names])
        is_right = np.array([n.startswith("r_") for n in joints.names])
        amp = np.where(is_leg, 0.35, 0.15)
        offset = np.where(is_right, math.pi, 0.0) + 0.7 * groups
        k = np.arange(7)
        self.u_star = amp[:, None] * np.sin(2 * math.pi * k[None, :] / 7 + offset[:, None])  # (J, 7)
        self.phase_star = np.where(is_right, 0.5, 0.0)
        self.weights = np.full(len(joints), 1.0 / len(joints))
        self.instability_weights = groups / groups.sum()
        sigma2 = 2 * self.options.sigma**2
        self.q0 = np.exp(-np.mean(self.u_star**2, axis=1) / sigma2)
        self.trunk_pitch = np.array([("pitch" in n and not n.startswith(("l_", "r_"))) for n in joints.names])

    @property
    def layout(self) -> ParameterLayout:
        return self._layout

    @property
    def fitness_scale(self) -> float:
        """The ``fitness_scale`` option: Acroban's CoM height, since its distances are Acroban's."""
        return self.options.fitness_scale

    @property
    def metric_names(self) -> tuple[str, ...]:
        """The metrics of every record (``time_to_fall`` NaN for a rollout that stood)."""
        return ("instability", "energy", "time_to_fall")

    def normalised_keypoints(self, params: np.ndarray) -> np.ndarray:
        j = self._layout.joints
        theta = self._layout.reshape(params)[..., KEYPOINTS]  # (n, J, 7)
        n, lo, hi = j.neutral[:, None], j.low[:, None], j.high[:, None]
        dev = theta - n
        side = np.where(dev >= 0, np.maximum(hi - n, 1e-12), np.maximum(n - lo, 1e-12))
        return dev / side

    def evaluate(self, params: np.ndarray, seeds: Sequence[np.random.SeedSequence]) -> list[Evaluation]:
        x = np.atleast_2d(self._layout.validate(params))
        if len(seeds) != len(x):
            raise ValueError(f"need one seed per candidate: {len(x)} candidates, {len(seeds)} seeds")
        # One candidate at a time: a vectorised reduction over the batch can round differently with
        # the batch's shape, and a record must not depend on which candidates share its batch.
        return [self._evaluate_one(row, seed) for row, seed in zip(x, seeds)]

    def _evaluate_one(self, x: np.ndarray, seed: np.random.SeedSequence | None) -> Evaluation:
        o = self.options
        p = self._layout.reshape(x)  # (J, 9)
        u = self.normalised_keypoints(x)  # (J, 7)
        e = np.mean((u - self.u_star) ** 2, axis=1)  # (J,)
        shape = (np.exp(-e / (2 * o.sigma**2)) - self.q0) / (1 - self.q0)
        timing = np.exp(-(((p[:, PERIOD] - o.ideal_period) / 0.5) ** 2)) * (
            1 + np.cos(2 * math.pi * (p[:, PHASE] - self.phase_star))
        ) / 2
        d = float(o.max_distance * np.sum(self.weights * shape * timing))
        instability = float(np.sqrt(np.sum(self.instability_weights * e)))
        lean = float(np.tanh(3.0 * np.mean(u[self.trunk_pitch, :]))) if self.trunk_pitch.any() else 0.0
        energy = float(np.sum(np.var(u, axis=1) / p[:, PERIOD]))
        if o.noise > 0:
            d += float(np.random.default_rng(seed).normal(0.0, o.noise))
        metrics = {"instability": instability, "energy": energy}
        if instability > o.fall_threshold:
            frac = (o.fall_threshold / instability) ** 8
            t_fall = o.t_end * frac
            metrics["time_to_fall"] = t_fall
            return Evaluation(d * frac + o.topple * lean, Status.FAILED, t_fall, metrics, failure="fell")
        metrics["time_to_fall"] = math.nan
        return Evaluation(d, Status.OK, o.t_end, metrics)
