"""Joint accelerations as a weighted sum of Gaussians in time, registered as ``accel-rbf``: the
policy of Stulp & Oudeyer's morphology study (Developmental Science 2017, its published code).

Per joint, ``K`` weights ``w_b`` (rad/s^2) shape the acceleration, from rest at the neutral angle::

    ydd(t) = sum_b w_b exp(-(t - c_b)^2 / (2 s^2)),   y(0) = neutral, yd(0) = 0
    s = 0.4 * tau / K,   c_b equally spaced over [4 s, tau - 4 s]

so ``y(t) = neutral + sum_b w_b Y_b(t)`` with ``Y_b`` the double integral of the Gaussian, computed
in closed form (error functions): exact at any time, linear in the weights. (The published code
integrates the same accelerations by Euler steps of 20 ms.)

Choices (options): ``n_basis`` K = 5 and ``duration`` tau = 0.5 s are the published code's. The
weights are not angles: their bound is ``+- weight_scale * h_j / max_b |Y_b(tau)|`` (``h_j`` the
joint's larger half range; at ``weight_scale`` 1 one basis at its bound moves the joint a half range
by the end), times the joint's open fraction, so that a frozen joint stays at its neutral angle
(the reason is :mod:`devlearn.primitives.dmp`'s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated

import numpy as np

from ..options import Range
from ..registry import primitives
from .base import Primitive


@dataclass(frozen=True)
class AccelRBFOptions:
    """Options of ``accel-rbf`` (see the module docstring)."""

    n_basis: Annotated[int, Range(ge=1)] = 5
    duration: Annotated[float, Range(gt=0, note="s")] = 0.5
    weight_scale: Annotated[float, Range(gt=0)] = 1.0



def position_basis(times: np.ndarray, n_basis: int, duration: float) -> np.ndarray:
    """(S, K): ``Y_b(t)``, the double integral from rest of the b-th Gaussian acceleration."""
    s = 0.4 * duration / n_basis
    c = np.linspace(4 * s, duration - 4 * s, n_basis) if n_basis > 1 else np.array([0.5 * duration])
    k = s * math.sqrt(2.0)
    t = np.asarray(times, dtype=float)[:, None]
    u0, u1 = -c[None, :] / k, (t - c[None, :]) / k

    from scipy.special import erf  # imported when a target is computed: import devlearn stays light

    def prim(u):  # an antiderivative of erf
        return u * erf(u) + np.exp(-u * u) / math.sqrt(math.pi)

    g0 = s * math.sqrt(math.pi / 2.0)  # integral of the Gaussian = g0 * (erf(u1) - erf(u0))
    return g0 * (k * (prim(u1) - prim(u0)) - t * erf(u0))


@primitives.register("accel-rbf")
class AccelRBF(Primitive):
    """Joint accelerations as K Gaussians in time (Stulp & Oudeyer 2017's policy), from rest."""

    Options = AccelRBFOptions
    name = "accel-rbf"

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(f"w{b}" for b in range(1, self.options.n_basis + 1))

    @property
    def angle_mask(self) -> np.ndarray:
        return np.zeros(self.params_per_joint, dtype=bool)

    def weight_bound(self) -> np.ndarray:
        """(J,) the weights' bound at a fully open joint (module docstring)."""
        o = self.options
        j = self.joints
        half = np.maximum(j.high - j.neutral, j.neutral - j.low)
        end = np.abs(position_basis(np.array([o.duration]), o.n_basis, o.duration)).max()
        return o.weight_scale * half / end

    def joint_box(self, lo_j: np.ndarray, hi_j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = (self.open_fraction(lo_j, hi_j) * self.weight_bound())[:, None]
        up = np.repeat(w, self.params_per_joint, axis=1)
        return -up, up

    def neutral(self) -> np.ndarray:
        return np.zeros((len(self.joints), self.params_per_joint))

    def targets(self, params: np.ndarray, times: np.ndarray) -> np.ndarray:
        p = self.batch(params)
        Y = position_basis(np.asarray(times, dtype=float).reshape(-1), self.options.n_basis, self.options.duration)
        return self.joints.neutral[None, None, :] + np.einsum("njk,sk->nsj", p, Y)
