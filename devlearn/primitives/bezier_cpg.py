"""Periodic Bézier CPG motor primitives (paper IV-A1), registered as ``bezier-cpg`` (the default).

Each actuated joint follows one periodic curve set by **9 parameters**, stored joint-major in the
flat parameter vector (joint ``j`` owns ``x[9*j : 9*j+9]``)::

    [ period T (s), theta_1 ... theta_7 (rad), phase phi (in periods) ]

* ``theta_1..theta_7`` are the angular keypoints, placed uniformly in time over the period at
  ``t_k = k*T/7`` (k = 0..6); an eighth control point equal to the first closes the loop at
  ``t_7 = T``, so the signal is periodic and continuous at the wrap (paper: "We add the last point
  equal to the first to impose the continuity").
* ``phi`` shifts the whole curve along the time axis by ``phi*T`` with ``phi`` in [-1/2, 1/2]
  (paper: "more or less period/2"). Expressing the phase in periods keeps its box fixed whatever
  the period.

Choice (the paper is vague, so this is an option, ``curve=``):

``"bezier"`` (default, the paper's words "a bezier curve defined by these key-points")
    one degree-7 Bézier curve over the 8 control points (t_k, theta_k). Because the control points'
    times are uniformly spaced, the curve's time coordinate is linear in the curve parameter
    (t = s*T), so theta(t) = sum_k B_{k,7}(t/T) theta_k exactly -- a Bernstein polynomial. The
    curve passes through the first (= last) keypoint and is attracted by the others; it is C0 at
    the wrap.
``"spline"``
    a closed piecewise-cubic Bézier spline through every keypoint (Catmull-Rom tangents), C1 at
    the wrap: use it when the gait should visit each keypoint exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from math import comb
from typing import Literal

import numpy as np

from ..registry import primitives
from .base import Primitive

N_KEYPOINTS = 7
PARAMS_PER_JOINT = 9  # period, 7 keypoints, phase
PERIOD, PHASE = 0, 8
KEYPOINTS = slice(1, 8)

Curve = Literal["bezier", "spline"]

_BERNSTEIN = np.array([comb(7, k) for k in range(8)], dtype=float)


def _bernstein(s: np.ndarray, control: np.ndarray) -> np.ndarray:
    """sum_k C(7,k) s^k (1-s)^(7-k) P_k for s (..., J) and control (N, J, 8) broadcast on s."""
    one_minus = 1.0 - s
    out = np.zeros_like(s)
    for k in range(8):
        out += _BERNSTEIN[k] * s**k * one_minus ** (7 - k) * control[..., k]
    return out


def _closed_spline(s: np.ndarray, keypoints: np.ndarray) -> np.ndarray:
    """Closed Catmull-Rom spline (as cubic Bézier pieces) through 7 keypoints at s = k/7."""
    n = N_KEYPOINTS
    u = s * n
    seg = np.minimum(np.floor(u).astype(int), n - 1)
    tau = u - seg
    idx = lambda off: np.take_along_axis(keypoints, (seg + off) % n, axis=-1)  # noqa: E731
    p0, p1, p2, p3 = idx(-1), idx(0), idx(1), idx(2)
    # Bézier control points of the Catmull-Rom segment p1 -> p2.
    b1 = p1 + (p2 - p0) / 6.0
    b2 = p2 - (p3 - p1) / 6.0
    om = 1.0 - tau
    return om**3 * p1 + 3 * om**2 * tau * b1 + 3 * om * tau**2 * b2 + tau**3 * p2


def cpg_targets(params: np.ndarray, times: np.ndarray, curve: Curve = "bezier") -> np.ndarray:
    """Target angle of every joint at every time, for a batch of parameter vectors.

    Parameters
    ----------
    params : (N, 9*J) or (9*J,) array, joint-major as documented in this module.
    times  : (S,) array of control times in seconds.
    curve  : "bezier" or "spline" (see the module docstring).

    Returns
    -------
    (N, S, J) array of target angles (rad); (S, J) when ``params`` is one vector.
    """
    params = np.asarray(params, dtype=float)
    single = params.ndim == 1
    p = np.atleast_2d(params)
    if p.shape[1] % PARAMS_PER_JOINT:
        raise ValueError(f"parameter vectors must have 9*J entries, got {p.shape[1]}")
    p = p.reshape(p.shape[0], -1, PARAMS_PER_JOINT)  # (N, J, 9)
    period = p[:, :, PERIOD]
    if np.any(period <= 0):
        raise ValueError("every period must be > 0")
    phase = p[:, :, PHASE]
    keys = p[:, :, KEYPOINTS]  # (N, J, 7)
    t = np.asarray(times, dtype=float)[None, :, None]  # (1, S, 1)
    s = np.mod(t / period[:, None, :] - phase[:, None, :], 1.0)  # (N, S, J) in [0, 1)
    if curve == "bezier":
        control = np.concatenate([keys, keys[:, :, :1]], axis=2)[:, None, :, :]  # (N, 1, J, 8)
        out = _bernstein(s, control)
    elif curve == "spline":
        keys_b = np.broadcast_to(keys[:, None, :, :], (*s.shape, N_KEYPOINTS))
        out = _closed_spline(s[..., None], keys_b)[..., 0]
    else:
        raise ValueError(f"curve must be 'bezier' or 'spline', got {curve!r}")
    return out[0] if single else out


PERIOD_RANGE = (0.5, 2.0)  # s: brackets a toddler's and a small servo humanoid's stride


@dataclass(frozen=True)
class BezierCPGOptions:
    """Options of ``bezier-cpg``, all the primitive's own (a joint table's ``[primitive]``, or a run's
    ``primitive_options``): ``curve`` (module docstring); ``period_range`` (s, default 0.5-2 s, which
    brackets a toddler's and a small servo humanoid's stride) and ``phase_range`` (periods), fixed
    and never gated, since the maturational constraint is on angles and timing is not one."""

    curve: Curve = "bezier"
    period_range: tuple[float, float] = PERIOD_RANGE
    phase_range: tuple[float, float] = (-0.5, 0.5)

    def __post_init__(self) -> None:
        """Checked where the options are built -- a joint table when it is read, a run's options --
        so a bad range is one line naming its owner before any rollout."""
        pr, ph = self.period_range, self.phase_range
        if len(pr) != 2 or not (0 < pr[0] < pr[1] < math.inf):
            raise ValueError(f"period_range must be [low, high] with 0 < low < high (s), got {list(pr)}")
        if len(ph) != 2 or not (-0.5 <= ph[0] < ph[1] <= 0.5):
            raise ValueError(f"phase_range must be [low, high] with -0.5 <= low < high <= 0.5 (periods), got {list(ph)}")


@primitives.register("bezier-cpg")
class BezierCPG(Primitive):
    """The paper's periodic CPG: per joint a period, 7 angular keypoints and a phase (IV-A1)."""

    Options = BezierCPGOptions
    name = "bezier-cpg"

    @property
    def periods(self) -> tuple[float, float]:
        """The period range (s). A CPG pickled when the range could be None (the joint table's, then
        always the default) reads as the default."""
        pr = self.options.period_range
        return PERIOD_RANGE if pr is None else (float(pr[0]), float(pr[1]))

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return ("period", *(f"key{k}" for k in range(1, N_KEYPOINTS + 1)), "phase")

    @property
    def angle_mask(self) -> np.ndarray:
        mask = np.zeros(PARAMS_PER_JOINT, dtype=bool)
        mask[KEYPOINTS] = True
        return mask

    def joint_box(self, lo_j: np.ndarray, hi_j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Keypoints take the joint's interval; period and phase keep their fixed ranges."""
        J = len(self.joints)
        low = np.empty((J, PARAMS_PER_JOINT))
        up = np.empty((J, PARAMS_PER_JOINT))
        low[:, PERIOD], up[:, PERIOD] = self.periods
        low[:, PHASE], up[:, PHASE] = self.options.phase_range
        low[:, KEYPOINTS] = np.asarray(lo_j)[:, None]
        up[:, KEYPOINTS] = np.asarray(hi_j)[:, None]
        return low, up

    def neutral(self) -> np.ndarray:
        """Every joint at its neutral angle, period 1 s and phase 0 (each clipped to its range)."""
        p = np.zeros((len(self.joints), PARAMS_PER_JOINT))
        p[:, PERIOD] = float(np.clip(1.0, *self.periods))
        p[:, KEYPOINTS] = self.joints.neutral[:, None]
        p[:, PHASE] = float(np.clip(0.0, *self.options.phase_range))
        return p

    def targets(self, params: np.ndarray, times: np.ndarray) -> np.ndarray:
        """:func:`cpg_targets` of a batch (n, 9*J): (n, S, J)."""
        return cpg_targets(self.batch(params).reshape(len(np.atleast_2d(params)), -1), times, self.options.curve)
