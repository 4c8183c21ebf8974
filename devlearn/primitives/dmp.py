"""A discrete dynamical movement primitive per joint (Ijspeert, Nakanishi, Hoffmann, Pastor & Schaal
2013), registered as ``dmp``: the parameterisation of Stulp & Oudeyer's reaching arm (ICDL 2012).

Per joint, with start ``y0`` (the joint's neutral angle), goal ``g`` and duration ``tau``::

    tau * dz/dt = alpha * (beta * (g - y) - z) + f(x)        transformation system
    tau * dy/dt = z
    tau * dx/dt = -alpha_x * x,  x(0) = 1                    canonical (phase) system
    f(x)        = x * sum_b psi_b(x) w_b / sum_b psi_b(x)    forcing term
    psi_b(x)    = exp(-(x - c_b)^2 / (2 s_b^2))              K Gaussian basis functions

The forcing term is not scaled by ``g - y0`` (dmpbbo's default): a movement whose goal is its start
(a frozen goal) can still move, as in a via-point task.

Integration. The phase is a fixed function of time, ``x(t) = exp(-alpha_x t / tau)``, so each
basis's forcing ``f_b(t)`` is too, and the transformation system is linear and time-invariant in
``e = y - g``. Hence ``y(t) = g + (y0 - g) h(t) + sum_b w_b r_b(t)`` with ``h`` the free response
from ``e = 1`` and ``r_b`` the response to ``f_b`` from rest. These ``K + 1`` responses are
integrated once per time grid by the exact discretisation of the linear system over a fixed step
``dt`` (matrix exponential, the forcing held at its mid-step value), then a batch is one matrix
product: exact for the linear part, second order in ``dt`` for the forcing, unconditionally stable.
Times between grid points are interpolated linearly.

Choices (options), each documented because the papers give no number for it:

* ``n_basis`` K = 5, ``duration`` tau = 0.5 s: Stulp & Oudeyer's arm code (5 basis functions per
  joint, a movement of 0.5 s).
* ``alpha`` = 25, ``beta`` = alpha / 4 (critical damping), ``alpha_x`` = 4.6 (the phase ends at
  1 % at ``tau``): Ijspeert et al.'s usual values.
* Centres ``c_b`` equally spaced in *time* over ``[0, tau]`` and mapped to phase; widths half the
  spacing, so neighbours cross at 0.61 of their peak: every part of the movement is reachable.
* ``goal``: ``neutral`` (default, the papers optimise the weights only) fixes ``g`` at the joint's
  neutral angle; ``learned`` adds ``g`` as the joint's last parameter, an angle gated by the
  joint's open interval.
* Weight range: ``+- weight_scale * alpha * beta * h_j`` with ``h_j`` the joint's larger half range
  (a constant forcing at the bound would hold the joint a full half range off its goal), *times
  the joint's open fraction* ``f_j`` of the maturational box. A frozen joint (``f_j = 0``) then has
  zero weights and stays at its neutral angle, and its reachable excursion grows with ``f_j`` as an
  angle's interval does: the weights are not angles, but they are what moves the joint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Annotated, Literal

import numpy as np

from ..memory import BYTES_PER_LAYOUT_PARAMETER, check_arrays
from ..options import Range
from ..registry import primitives
from .base import Primitive


@dataclass(frozen=True)
class DMPOptions:
    """Options of ``dmp`` (see the module docstring for each one's reason)."""

    n_basis: Annotated[int, Range(ge=1)] = 5
    duration: Annotated[float, Range(gt=0, note="s")] = 0.5
    alpha: Annotated[float, Range(gt=0)] = 25.0
    # None: alpha / 4 (critical damping)
    beta: Annotated[float, Range(gt=0, note="none: alpha / 4, critical damping")] | None = None
    alpha_x: Annotated[float, Range(gt=0)] = 4.6
    goal: Literal["neutral", "learned"] = "neutral"
    weight_scale: Annotated[float, Range(gt=0)] = 1.0
    dt: Annotated[float, Range(gt=0, note="s")] = 0.001


    @property
    def beta_value(self) -> float:
        return self.alpha / 4.0 if self.beta is None else self.beta


def basis_centres_widths(n_basis: int, alpha_x: float) -> tuple[np.ndarray, np.ndarray]:
    """Centres in phase (equally spaced in time over the movement) and widths (half the spacing)."""
    c = np.exp(-alpha_x * np.linspace(0.0, 1.0, n_basis))
    if n_basis == 1:
        return c, np.array([0.5])
    gaps = np.abs(np.diff(c))
    return c, 0.5 * np.append(gaps, gaps[-1])


def forcing_basis(x: np.ndarray, n_basis: int, alpha_x: float) -> np.ndarray:
    """(len(x), K): ``x * psi_b(x) / sum psi(x)``, the forcing term of unit weight ``w_b``."""
    c, s = basis_centres_widths(n_basis, alpha_x)
    psi = np.exp(-0.5 * ((x[:, None] - c[None, :]) / s[None, :]) ** 2)
    return x[:, None] * psi / np.maximum(psi.sum(axis=1, keepdims=True), 1e-300)


@lru_cache(maxsize=32)
def _responses(options: DMPOptions, times: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """``h`` (S,) and ``r`` (S, K) of the module docstring at ``times``."""
    o = options
    tau, a, b = o.duration, o.alpha, o.beta_value
    t_end = max(max(times), 0.0)
    n_steps = int(math.ceil(t_end / o.dt - 1e-9))
    grid = o.dt * np.arange(n_steps + 1)
    A = np.array([[0.0, 1.0 / tau], [-a * b / tau, -a / tau]])  # d[e, z]/dt = A [e, z] + [0, f/tau]
    from scipy.linalg import expm  # imported when a DMP is built: import devlearn stays light

    Phi = expm(A * o.dt)
    Gam = np.linalg.solve(A, (Phi - np.eye(2)) @ np.array([0.0, 1.0 / tau]))  # zero-order hold of f
    mid = grid[:-1] + 0.5 * o.dt
    f = forcing_basis(np.exp(-o.alpha_x * mid / tau), o.n_basis, o.alpha_x)  # (steps, K)
    inputs = np.concatenate([np.zeros((n_steps, 1)), f], axis=1)  # column 0: the free response
    state = np.zeros((2, o.n_basis + 1))
    state[0, 0] = 1.0  # e(0) = 1 for h, rest for every r_b
    e = np.empty((n_steps + 1, o.n_basis + 1))
    e[0] = state[0]
    for k in range(n_steps):
        state = Phi @ state + Gam[:, None] * inputs[k][None, :]
        e[k + 1] = state[0]
    t = np.asarray(times, dtype=float)
    out = np.stack([np.interp(t, grid, e[:, m]) for m in range(o.n_basis + 1)], axis=1)
    return out[:, 0], out[:, 1:]


@primitives.register("dmp")
class DMP(Primitive):
    """A discrete DMP per joint (Ijspeert et al. 2013): K basis weights, optionally the goal."""

    Options = DMPOptions
    name = "dmp"

    def __init__(self, joints, options=None):
        super().__init__(joints, options)
        n = len(self.joints) * self.params_per_joint
        check_arrays("primitive 'dmp' option 'n_basis'", f"n_basis = {self.options.n_basis:,} asks {n:,} parameters "
                     f"({self.params_per_joint:,} per joint x {len(self.joints)} joints)", n * BYTES_PER_LAYOUT_PARAMETER)

    @property
    def params_per_joint(self) -> int:
        return self.options.n_basis + (self.options.goal == "learned")  # without building every name

    def check_memory(self, n_samples: int, t_end: float) -> None:
        """The responses' arrays (module docstring: ``n_basis + 1`` responses on the ``dt`` grid, then
        at the ``n_samples`` times) fit in memory: refused before they exist."""
        o = self.options
        steps = math.ceil(max(t_end, 0.0) / o.dt - 1e-9) + 1
        need = 8.0 * (o.n_basis + 1) * (4 * steps + 2 * n_samples)
        check_arrays("primitive 'dmp' options 'dt' and 'n_basis'", f"dt = {o.dt:g} s and n_basis = {o.n_basis:,} ask "
                     f"{steps:,} integration steps x {o.n_basis + 1:,} responses over {t_end:g} s", need,
                     "a coarser dt or fewer basis functions (the published arm's: 0.001 s, 5)")

    @property
    def parameter_names(self) -> tuple[str, ...]:
        names = tuple(f"w{b}" for b in range(1, self.options.n_basis + 1))
        return (*names, "goal") if self.options.goal == "learned" else names

    @property
    def angle_mask(self) -> np.ndarray:
        mask = np.zeros(self.params_per_joint, dtype=bool)
        if self.options.goal == "learned":
            mask[-1] = True
        return mask

    def weight_bound(self) -> np.ndarray:
        """(J,) the weights' bound at a fully open joint (module docstring)."""
        j = self.joints
        half = np.maximum(j.high - j.neutral, j.neutral - j.low)
        return self.options.weight_scale * self.options.alpha * self.options.beta_value * half

    def joint_box(self, lo_j: np.ndarray, hi_j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Weights within ``+- f_j * weight_bound``; a learned goal within the joint's interval."""
        K = self.options.n_basis
        w = (self.open_fraction(lo_j, hi_j) * self.weight_bound())[:, None]
        low = np.empty((len(self.joints), self.params_per_joint))
        up = np.empty_like(low)
        low[:, :K], up[:, :K] = -w, w
        if self.options.goal == "learned":
            low[:, K], up[:, K] = lo_j, hi_j
        return low, up

    def neutral(self) -> np.ndarray:
        """Zero weights (and the goal at the neutral angle): the joint rests at its neutral angle."""
        p = np.zeros((len(self.joints), self.params_per_joint))
        if self.options.goal == "learned":
            p[:, -1] = self.joints.neutral
        return p

    def targets(self, params: np.ndarray, times: np.ndarray) -> np.ndarray:
        """``y(t) = g + (y0 - g) h(t) + sum_b w_b r_b(t)`` for every row and joint: (n, S, J)."""
        p = self.batch(params)
        K = self.options.n_basis
        times = np.asarray(times, dtype=float).reshape(-1)
        self.check_memory(times.size, float(times.max(initial=0.0)))
        h, r = _responses(self.options, tuple(float(t) for t in np.asarray(times, dtype=float).reshape(-1)))
        y0 = self.joints.neutral[None, :]  # (1, J)
        g = p[:, :, K] if self.options.goal == "learned" else np.broadcast_to(y0, p.shape[:2])
        return g[:, None, :] + (y0 - g)[:, None, :] * h[None, :, None] + np.einsum("njk,sk->nsj", p[:, :, :K], r)
