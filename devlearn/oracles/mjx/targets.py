"""Servo targets on the device: a primitive's curve computed inside the program from its parameters.

The CPU oracle computes every rollout's targets in host numpy, candidate by candidate
(:meth:`~devlearn.oracles.mujoco_oracle.MujocoOracle.targets`), and a block of them is a dense
(n, n_steps, J) array: 4-5 ms of host CPU and 0.16 MB per Acroban rollout, serial in the process
that feeds the device. A primitive with a device port sends its parameters instead (9 numbers a
joint for the Bézier CPG) and the program computes the same targets itself, by the same rule:

* the curve at every servo update time (``CompiledRobot.times``), in the device's precision;
* blended in by the start ramp, ``q_init + ramp (curve - q_init)``;
* held between updates: physics step ``s`` reads update ``update_of_step[s]``.

:func:`device_curve` is the port's registry: the Bézier CPG (both of its curves) has one; another
primitive returns None and its targets are computed on the host and shipped dense, as before. The
CPU primitive stays the reference: ``tests/test_mjx_targets.py`` compares the two (float32 on the
device: agreement to about 1e-6 rad, a thousandth of a servo's resolution).
"""

from __future__ import annotations

from collections.abc import Callable
from math import comb
from typing import Any

import numpy as np

from ...primitives.base import Primitive
from ...primitives.bezier_cpg import KEYPOINTS, N_KEYPOINTS, PARAMS_PER_JOINT, PERIOD, PHASE, BezierCPG

Curve = Callable[[Any, Any], Any]  # (params (9 J,), times (S,)) -> angles (S, J), jnp arrays


def _bezier(keys: Any, s: Any) -> Any:
    """The degree-7 Bernstein polynomial of the CPU's ``_bernstein``: keys (J, 7), s (S, J)."""
    import jax.numpy as jnp

    control = jnp.concatenate([keys, keys[:, :1]], axis=1)  # (J, 8): the first point closes the loop
    one_minus = 1.0 - s
    out = jnp.zeros_like(s)
    for k in range(N_KEYPOINTS + 1):
        out = out + comb(N_KEYPOINTS, k) * s**k * one_minus ** (N_KEYPOINTS - k) * control[None, :, k]
    return out


def _spline(keys: Any, s: Any) -> Any:
    """The closed Catmull-Rom spline of the CPU's ``_closed_spline``: keys (J, 7), s (S, J)."""
    import jax.numpy as jnp

    n = N_KEYPOINTS
    u = s * n
    seg = jnp.minimum(jnp.floor(u).astype(jnp.int32), n - 1)
    tau = u - seg
    cols = jnp.arange(keys.shape[0])[None, :]

    def at(off: int) -> Any:
        return keys[cols, (seg + off) % n]  # (S, J)

    p0, p1, p2, p3 = at(-1), at(0), at(1), at(2)
    b1 = p1 + (p2 - p0) / 6.0
    b2 = p2 - (p3 - p1) / 6.0
    om = 1.0 - tau
    return om**3 * p1 + 3 * om**2 * tau * b1 + 3 * om * tau**2 * b2 + tau**3 * p2


def _cpg(curve: str) -> Curve:
    """The Bézier CPG's :func:`~devlearn.primitives.bezier_cpg.cpg_targets` for one candidate, in jnp."""
    shape = _bezier if curve == "bezier" else _spline

    def targets(params: Any, times: Any) -> Any:
        import jax.numpy as jnp

        p = params.reshape(-1, PARAMS_PER_JOINT)  # (J, 9), joint-major as on the CPU
        period, phase, keys = p[:, PERIOD], p[:, PHASE], p[:, KEYPOINTS]
        s = jnp.mod(times[:, None] / period[None, :] - phase[None, :], 1.0)  # (S, J) in [0, 1)
        return shape(keys, s)

    return targets


def device_curve(primitive: Primitive) -> tuple[Curve, tuple] | None:
    """The device port of ``primitive``'s curve and the key it compiles under (its options that
    change the program), or None when it has none: its targets then travel dense from the host."""
    if type(primitive) is BezierCPG and primitive.options.curve in ("bezier", "spline"):
        return _cpg(primitive.options.curve), ("bezier-cpg", primitive.options.curve)
    return None


def servo_table(robot: Any, fn: Curve, dtype: Any) -> Callable[[Any], Any]:
    """``params (P,) -> (n_updates, J)``: the targets of every servo update of one candidate, the
    curve blended in by the start ramp as the CPU oracle blends it (``q_init + ramp (curve - q_init)``)."""
    times = np.asarray(robot.times, dtype=dtype)
    q_init = np.asarray(robot.q_init, dtype=dtype)
    ramp = np.asarray(robot.ramp, dtype=dtype)[:, None]

    def table(params: Any) -> Any:
        return q_init + ramp * (fn(params, times) - q_init)

    return table


def hold_index(update_of_step: np.ndarray, n_chunks: int, chunk: int) -> np.ndarray:
    """(n_chunks, chunk) the servo update each physics step holds, the last one repeated over the
    padding of the final chunk (steps beyond the rollout are never applied)."""
    n = n_chunks * chunk
    idx = np.asarray(update_of_step, dtype=np.int32)
    if n > len(idx):
        idx = np.concatenate([idx, np.full(n - len(idx), idx[-1], dtype=np.int32)])
    return idx.reshape(n_chunks, chunk)
