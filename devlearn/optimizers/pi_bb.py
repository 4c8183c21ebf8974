"""PI-BB: the black-box form of PI^2 (Stulp & Sigaud 2012), registered as ``pi2``.

References
    [SS12a] F. Stulp, O. Sigaud. *Policy Improvement Methods: Between Black-Box Optimization and
            Episodic Reinforcement Learning*. 2012 (hal-00738463): PI^BB, reward-weighted averaging
            with PI^2's cost-to-weight mapping and a decaying covariance.
    [SS12b] F. Stulp, O. Sigaud. *Path Integral Policy Improvement with Covariance Matrix
            Adaptation*. ICML 2012: the covariance adapted from the weighted samples (PI^2-CMA).
    dmpbbo's ``bbo/updaters.py`` (Stulp): ``costs_to_weights``, ``UpdaterCovarDecay`` and
            ``UpdaterCovarAdaptation``, the reference implementation :func:`pi_bb_update` follows.

One iteration, with ``theta`` the mean and ``Sigma`` the covariance:

    exploration   theta_k ~ N(theta, Sigma), k = 1..K, clipped into the box        [SS12a]
    weights       P_k = exp(-h (J_k - min J) / (max J - min J)) / sum_l (...)       [SS12a]
    mean          theta_new = sum_k P_k theta_k                                     [SS12a]
    covariance    decay:  Sigma_new = lambda^2 Sigma                                [SS12a], dmpbbo
                  adapt:  Sigma_new = (1 - eta) Sigma + eta sum_k P_k (theta_k - theta)(theta_k - theta)^T
                                                                                    [SS12b], dmpbbo

Choices (options):

* **Diagonal covariance by default** (``diagonal=True``). A full covariance estimated from K = 30
  samples in 153 dimensions has rank at most 30: with learning rate 1 it collapses onto that
  30-dimensional subspace at once, and even low-pass filtered it spends its few degrees of freedom
  on noise. The diagonal has 153 entries, each averaged over all K samples.
* **Learning rate eta = 0.3 below 1, and a floor**: adaptation with rate 1 collapses the
  distribution within a few updates from 20-40 samples (measured); dmpbbo's ``learning_rate`` and
  ``diagonal_min`` exist for this. The floor and a cap are fractions of the *current* box width
  (``min_std``, ``max_std``); with ``widen="scale"`` a widening box stretches the covariance
  with it (default ``keep``): the box rules of :mod:`devlearn.optimizers._bounds`.
* **Clipping**: samples are clipped into the box and the update uses the clipped, evaluated
  points. The new mean, a convex combination of points in the box, stays in the box.
* Costs are the loop's losses (``feedback.loss``, :mod:`devlearn.outcome`): falls and divergences
  rank last by the single loss policy; no penalty of PI-BB's own.

The published code's rules, as options (``dmp_bbo_matlab`` at bb8357c, the code of Stulp &
Oudeyer's proximo-distal studies; off by default, so that earlier runs are unchanged):

* ``covar_bounds = (relative, floor, cap)`` bounds the eigenvalues of each distribution's
  covariance, in the parameters' own (squared) units: cap them at ``cap``, then raise them to
  ``max(floor, relative * largest)`` (``evolutionaryoptimization/boundcovar.m``, lines 81-99, the
  largest taken after the cap). The code's set-up is ``(0.05, 0.05, 10)``
  (``proximodistalmaturation/maturationoptimization.m``, line 53). It replaces the width rule
  (``min_std``, ``max_std``): the code bounds the covariance, not the box. The relative floor keeps
  every parameter of a distribution exploring at least a twentieth of its most explored one.
* ``covar_block = n``: the distributions are consecutive blocks of ``n`` parameters, bounded each
  on its own, with no covariance between blocks: the code keeps one distribution per joint
  (``update_distributions.m``, lines 131-182), ``n`` = the primitive's parameters per joint (5).
  None: one distribution over every parameter.
* ``covar_init``: the initial variance of every parameter (and of a released one), in its own
  units, instead of ``(sigma0 * width)^2``: the code's ``covar_init = 0.05 * eye`` (line 45).
* ``first_is_mean``: the first sample of each batch is the mean itself, so that every update
  evaluates the current mean (``generate_samples.m``, lines 64-67; on by default in
  ``evolutionaryoptimization.m``, line 64). Its deviation from the mean is 0, so it pulls the
  covariance estimate towards 0 in proportion to its weight.

With the bounds on, a parameter of zero width (frozen by the schedule) keeps variance 0 and is left
out of its block: the code has no box, and a variance on a frozen parameter would never reach a
rollout but would count as exploration.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal, NamedTuple

import numpy as np

from ..box import Box
from ..options import Range
from ..registry import optimizers
from ._bounds import released, widening
from .base import Feedback, Optimizer


def pi_bb_weights(costs: np.ndarray, eliteness: float) -> np.ndarray:
    """PI^2's weights [SS12a]: ``exp(-h (J - min J)/(max J - min J))``, normalised to sum 1.

    Equal costs give equal weights (dmpbbo's ``costs_to_weights``).
    """
    costs = np.asarray(costs, dtype=float)
    span = costs.max() - costs.min()
    if span <= 0:
        w = np.ones_like(costs)
    else:
        w = np.exp(-eliteness * (costs - costs.min()) / span)
    return w / w.sum()


class PIBBUpdate(NamedTuple):
    mean: np.ndarray
    covar: np.ndarray
    weights: np.ndarray


def pi_bb_update(
    mean: np.ndarray,
    covar: np.ndarray,
    samples: np.ndarray,
    costs: np.ndarray,
    *,
    eliteness: float = 10.0,
    covariance: Literal["adapt", "decay"] = "adapt",
    learning_rate: float = 0.3,
    decay: float = 0.95,
    diagonal: bool = True,
) -> PIBBUpdate:
    """One PI-BB update of ``N(mean, covar)`` from ``samples`` (K, d) and their ``costs`` (K,).

    A pure function (like dmpbbo's ``Updater.update_distribution``); bounds are applied by the
    caller. ``covar`` is a (d, d) matrix (diagonal when ``diagonal``).
    """
    samples = np.asarray(samples, dtype=float)
    w = pi_bb_weights(costs, eliteness)  # P_k
    mean_new = w @ samples  # theta_new = sum_k P_k theta_k
    if covariance == "decay":
        covar_new = decay**2 * covar  # Sigma_new = lambda^2 Sigma (dmpbbo's covar_decay_factor)
    else:
        eps = samples - mean  # theta_k - theta, around the *old* mean [SS12b]
        if diagonal:
            covar_new = np.diag(w @ eps**2)
        else:
            covar_new = (w[:, None] * eps).T @ eps  # sum_k P_k eps_k eps_k^T
        covar_new = (1 - learning_rate) * covar + learning_rate * covar_new  # low-pass filter (dmpbbo)
    if diagonal:
        covar_new = np.diag(np.diag(covar_new))
    return PIBBUpdate(mean_new, covar_new, w)


@dataclass(frozen=True)
class PIBBOptions:
    """Options of ``pi2``.

    ``batch_size`` K (30, the paper's batch). ``eliteness`` h (10, as in [SS12a] and dmpbbo).
    ``covariance``: ``adapt`` [SS12b] or ``decay`` [SS12a]. ``learning_rate`` eta of the adaptation
    (0.3). ``decay`` lambda of the decay variant (0.95). ``diagonal``: see the module docstring.
    ``sigma0``: initial standard deviation, and that of a released parameter, as a fraction of the
    box width. ``min_std``/``max_std``: floor and cap as fractions of the current width.
    ``widen``: how the covariance follows a widening box (:mod:`devlearn.optimizers._bounds`, rule 3).
    ``x0``: the initial mean (None: the box's neutral point, :meth:`Optimizer.start_point`).
    ``covar_bounds``, ``covar_block``, ``covar_init``, ``first_is_mean``: the published code's
    rules, off by default (module docstring).
    """

    batch_size: Annotated[int, Range(ge=2)] = 30
    eliteness: Annotated[float, Range(gt=0)] = 10.0
    covariance: Literal["adapt", "decay"] = "adapt"
    learning_rate: Annotated[float, Range(gt=0, le=1)] = 0.3
    decay: Annotated[float, Range(gt=0, le=1)] = 0.95
    diagonal: bool = True
    sigma0: float = 0.25
    min_std: float = 0.01
    max_std: float = 1.0 / 3.0
    widen: Literal["keep", "scale"] = "keep"
    x0: tuple[float, ...] | None = None
    covar_bounds: tuple[float, float, float] | None = None  # the code's (0.05, 0.05, 10), cap inf: none; None: min_std/max_std
    # parameters per distribution (the code's: per joint, 5); None: one
    covar_block: Annotated[int, Range(ge=1)] | None = None
    # initial variance in parameter units (the code's 0.05); None: sigma0
    covar_init: Annotated[float, Range(gt=0, note="variance in parameter units")] | None = None
    first_is_mean: bool = False  # the code's default is on

    def __post_init__(self) -> None:
        if self.covar_bounds is not None:
            if len(self.covar_bounds) != 3:
                raise ValueError(f"covar_bounds must be (relative, floor, cap), got {self.covar_bounds}")
            rel, floor, cap = (float(v) for v in self.covar_bounds)
            if not (0 <= rel <= 1 and 0 <= floor <= cap and np.isfinite(floor)):
                raise ValueError(f"covar_bounds must be (relative in [0, 1], floor, cap) with 0 <= floor <= cap "
                                 f"(cap inf: none), got {self.covar_bounds}")
        if not (0 <= self.min_std <= self.sigma0 <= self.max_std):
            raise ValueError(
                f"need 0 <= min_std <= sigma0 <= max_std, got {self.min_std}, {self.sigma0}, {self.max_std}"
            )


def _limit_covar(covar: np.ndarray, box: Box, min_std: float, max_std: float) -> np.ndarray:
    """Scale rows and columns so each standard deviation lies in ``[min_std, max_std] * width``
    (``D C D``: keeps the correlations and positive semi-definiteness)."""
    std = np.sqrt(np.maximum(np.diag(covar), 0.0))
    target = np.clip(std, min_std * box.width, max_std * box.width)
    scale = np.divide(target, std, out=np.zeros_like(std), where=std > 0)
    out = covar * scale[:, None] * scale[None, :]
    zero = (std <= 0) & (target > 0)  # a variance at 0 cannot be scaled: set it to the floor
    out[zero, :] = 0.0
    out[:, zero] = 0.0
    out[zero, zero] = target[zero] ** 2
    return out


def bound_covar(covar: np.ndarray, bounds: tuple[float, float, float], block: int | None,
                free: np.ndarray) -> np.ndarray:
    """The code's eigenvalue bounds (module docstring) on each block of ``block`` consecutive free
    parameters: cap, then ``max(floor, relative * largest)``; no covariance between blocks, and 0
    for a parameter not ``free``. A diagonal block is bounded on its diagonal, exactly."""
    rel, floor, cap = (float(v) for v in bounds)
    d = len(covar)
    size = d if block is None else block
    out = np.zeros_like(covar)
    for start in range(0, d, size):
        idx = np.arange(start, min(start + size, d))
        idx = idx[free[idx]]
        if not idx.size:
            continue
        sub = covar[np.ix_(idx, idx)]
        diagonal = not np.any(sub - np.diag(np.diag(sub)))
        vals, vecs = (np.diag(sub).copy(), None) if diagonal else np.linalg.eigh(sub)
        vals = np.minimum(vals, cap)  # boundcovar.m, lines 81-84: the cap first
        vals = np.maximum(vals, max(floor, rel * float(vals.max())))  # lines 87-99: then both floors
        out[np.ix_(idx, idx)] = np.diag(vals) if vecs is None else (vecs * vals) @ vecs.T
    return out


@optimizers.register("pi2")
class PIBB(Optimizer):
    """PI-BB (Stulp & Sigaud 2012), PI^2's black-box form: reward-weighted averaging, diagonal covariance."""

    Options = PIBBOptions
    name = "pi2"

    def __init__(self, dim, rng, options=None):
        super().__init__(dim, rng, options)
        self.mean: np.ndarray | None = None
        self.covar: np.ndarray | None = None
        self.box: Box | None = None

    def _state(self) -> tuple[np.ndarray, np.ndarray, Box]:
        """The distribution and its box; the first ask sets them (tell before it is refused)."""
        if self.mean is None or self.covar is None or self.box is None:
            raise RuntimeError("pi2 has no search distribution before its first ask")
        return self.mean, self.covar, self.box

    def _initial_variance(self, width: np.ndarray) -> np.ndarray:
        """A new parameter's variance: ``covar_init`` where set, else ``(sigma0 * width)^2``."""
        o = self.options
        return (o.sigma0 * width) ** 2 if o.covar_init is None else np.full(width.shape, float(o.covar_init))

    def _limit(self, covar: np.ndarray, box: Box) -> np.ndarray:
        """The covariance within its bounds: the code's (``covar_bounds``) or the width rule."""
        o = self.options
        if o.covar_bounds is None:
            return _limit_covar(covar, box, o.min_std, o.max_std)
        return bound_covar(covar, o.covar_bounds, o.covar_block, box.width > 0)

    def _follow(self, box: Box) -> None:
        o = self.options
        if self.mean is None:
            mean = self.start_point(box)
            covar = np.diag(self._initial_variance(box.width))
        else:
            mean, covar, previous = self._state()
            if o.widen == "scale":  # stretch the distribution with the box: D C D
                f = widening(previous, box)
                covar = covar * f[:, None] * f[None, :]
            newly = released(previous, box)
            if newly.any():  # a released parameter starts afresh, uncorrelated
                covar[newly, :] = 0.0
                covar[:, newly] = 0.0
                covar[newly, newly] = self._initial_variance(box.width[newly])
            mean = box.clip(mean)
        self.mean = mean
        self.covar = self._limit(covar, box)
        self.box = box

    def _ask(self, box: Box, n: int | None = None) -> np.ndarray:
        if self.mean is None or box != self.box:
            self._follow(box)
        mean, covar, _ = self._state()
        K = self.options.batch_size if n is None else n
        z = self.rng.standard_normal((K, self.dim))
        if self.options.diagonal:
            noise = z * np.sqrt(np.diag(covar))
        else:
            vals, vecs = np.linalg.eigh(covar)
            noise = z @ (vecs * np.sqrt(np.maximum(vals, 0.0))).T
        if self.options.first_is_mean and K:
            noise[0] = 0.0  # generate_samples.m, lines 64-67: drawn, then replaced by the mean
        return box.clip(mean + noise)  # theta_k ~ N(theta, Sigma), clipped into the box

    def next_batch_size(self) -> int | None:
        return self.options.batch_size

    def search_mean(self) -> np.ndarray | None:
        return None if self.mean is None else self.mean.copy()

    def recommendation(self) -> np.ndarray | None:
        """The distribution's mean theta (inside the box: every update clips it)."""
        return self.search_mean()

    def exploration_variances(self) -> np.ndarray | None:
        """The diagonal of the covariance Sigma (None before the first ask)."""
        return None if self.covar is None else np.diag(self.covar).copy()

    def _tell(self, feedback: Feedback) -> None:
        o = self.options
        mean, covar, box = self._state()
        upd = pi_bb_update(
            mean, covar, feedback.candidates, feedback.loss, eliteness=o.eliteness,
            covariance=o.covariance, learning_rate=o.learning_rate, decay=o.decay, diagonal=o.diagonal,
        )
        self.mean = box.clip(upd.mean)  # already inside (convex combination); absorbs round-off
        self.covar = self._limit(upd.covar, box)
