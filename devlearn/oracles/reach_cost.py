"""The reach cost of Stulp & Oudeyer's arm, as a pure function of trajectories (any simulator).

For a batch of ``n`` movements sampled every ``dt`` seconds at ``S`` times, with the end effector
``ee`` (n, S, 2) and the joint angles ``q`` (n, S, J) in proximo-distal order::

    distance      d = |ee[:, k] - target|                 k: the via-point sample (default: the last)
    acceleration  A = sum_t sum_j v_j * 0.5 * qdd[t, j]^2,  v_j = (J + 1 - j) / sum_i i
    limit         L = max_t |q[t, J]|                     the hand joint's largest excursion
    cost          = distance_weight * d^2 + acceleration_weight * A + limit_weight * L

The weights default to the published code of the Developmental Science 2017 study (100 and 1e-5):
the squared distance dominates, and the acceleration term, heavier on proximal joints (``v_j``
falls from shoulder to hand, summing to 1), prefers smooth movements that spare the shoulder.
Accelerations are second differences of the sampled angles (the ends repeat their neighbour), so
the cost reads only the trajectory and applies to a kinematic arm and a simulated one alike.

The limit term is the published code's ``costs_lim`` (``dmp_bbo_matlab``,
``proximodistalmaturation/task_maturation.m`` at bb8357c, lines 74-77: ``max_angle =
max(abs(angles(:,end)))``, the last column being the last joint, added with weight 1 to the total
at line 98; present since the folder's first commit f1fb7f1, lines 66-69 and 79). It charges the
hand joint for bending, so the optimum reaches with the proximal joints. ``limit_weight`` defaults to
0, devlearn's earlier cost: then the term is not computed at all and every cost is as before, bit
for bit; the code's set-up is ``limit_weight = 1``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ReachCost:
    """The terms of the reach cost per movement, each (n,)."""

    cost: np.ndarray
    distance: np.ndarray
    acceleration: np.ndarray
    limit: np.ndarray | None = None  # max_t |q_J(t)|; None when limit_weight is 0 (not computed)


def proximal_weights(n_joints: int) -> np.ndarray:
    """``v_j = (J + 1 - j) / sum_i i`` for j = 1..J: heavier at the shoulder, summing to 1."""
    j = np.arange(1, n_joints + 1, dtype=float)
    return (n_joints + 1 - j) / j.sum()


def joint_accelerations(q: np.ndarray, dt: float) -> np.ndarray:
    """(n, S, J) second differences of ``q`` over time; the first and last samples repeat their
    neighbour's (fewer than 3 samples: zeros)."""
    q = np.asarray(q, dtype=float)
    acc = np.zeros_like(q)
    if q.shape[1] < 3:
        return acc
    acc[:, 1:-1] = (q[:, 2:] - 2.0 * q[:, 1:-1] + q[:, :-2]) / (dt * dt)
    acc[:, 0], acc[:, -1] = acc[:, 1], acc[:, -2]
    return acc


def reach_cost(ee: np.ndarray, q: np.ndarray, dt: float, target: np.ndarray, *, via_index: int = -1,
               distance_weight: float = 100.0, acceleration_weight: float = 1e-5,
               limit_weight: float = 0.0) -> ReachCost:
    """The reach cost of the module docstring for ``ee`` (n, S, 2) and ``q`` (n, S, J)."""
    ee = np.asarray(ee, dtype=float)
    d = np.linalg.norm(ee[:, via_index, :] - np.asarray(target, dtype=float)[None, :], axis=-1)
    acc = joint_accelerations(q, dt)
    A = np.einsum("nsj,j->n", 0.5 * acc * acc, proximal_weights(q.shape[2]))
    cost = distance_weight * d * d + acceleration_weight * A
    if limit_weight == 0:  # devlearn's earlier cost, to the bit: no term added
        return ReachCost(cost, d, A)
    L = np.abs(np.asarray(q, dtype=float)[:, :, -1]).max(axis=1)
    return ReachCost(cost + limit_weight * L, d, A, L)
