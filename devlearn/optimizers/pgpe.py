"""PGPE: policy gradients with parameter-based exploration (Sehnke et al. 2010), in torch.

Reference
    [S10] F. Sehnke, C. Osendorfer, T. Rueckstiess, A. Graves, J. Peters, J. Schmidhuber.
          *Parameter-exploring policy gradients*. Neural Networks 23(4):551-559, 2010; and Sehnke's
          own implementation, PyBrain's ``optimization/finitedifference/pgpe.py`` (reward
          normalisation, moving-average baseline, positive-only sigma updates).

The search distribution is a diagonal Gaussian over the parameters, ``theta ~ N(mu, diag(sigma^2))``.
Each iteration draws ``pairs`` symmetric pairs ``theta+- = mu +- eps``, ``eps ~ N(0, sigma^2)``
[S10, symmetric sampling], clipped into the box, and takes one natural-gradient step. The gradient
of the expected reward is the likelihood-ratio estimate [S10, the PGPE gradient]

    grad_rho J ~ 1/N sum_n grad_rho log p(theta_n | rho) (r_n - b),   rho = (mu, sigma),

computed here by torch autograd from ``torch.distributions.Normal(mu, sigma).log_prob`` (which
gives grad_mu log p = (theta - mu)/sigma^2 and grad_sigma log p = ((theta - mu)^2 - sigma^2)/sigma^3).
It is premultiplied by the inverse Fisher information of the Gaussian, diag(sigma^2) for mu and
diag(sigma^2/2) for sigma: the natural gradient. For symmetric pairs this step is *exactly*
Sehnke's symmetric-sampling update with his reward normalisation [S10; PyBrain]:

    mu    += alpha_mu    * eps * (r+ - r-) / (2m - r+ - r-)
    sigma += alpha_sigma * ((r+ + r-)/2 - b) / (m - b) * (eps^2 - sigma^2) / sigma

(``m`` the best reward so far, ``b`` the moving-average baseline), which
``tests/test_optimizers_rules.py`` checks against the closed form. In the estimator, the mean
terms of a pair use the pair's mean reward as baseline (so ``b`` cancels as in [S10]), the sigma
terms the moving average ``b``; each pair's mean step is normalised by ``2m - r+ - r-`` and the
sigma step by ``m - b``, and the steps are averaged over pairs.

Choices (options): rewards are ``-feedback.loss``, the loop's single loss policy
(:mod:`devlearn.outcome`); ``b`` starts at the first batch's mean reward and is then updated
``b <- 0.9 b + 0.1 mean(r)`` after each step (PyBrain); sigma follows only pairs better than the
baseline (``positive_sigma``, PyBrain); step sizes alpha_mu = alpha_sigma = 0.2 and 5 pairs (10
rollouts) per step, chosen on the benchmark functions: PGPE makes one step per ask, and a sweep at
3,000 rollouts (10-D and 153-D sphere, 10-D Rosenbrock, 153-D Rastrigin) found 3-5 pairs per step
and alpha_sigma = 0.2 best by far, and alpha_mu between 0.2 and 1 to matter little. Samples are
clipped into the box and the gradient is taken at the clipped, evaluated points; ``mu`` is kept in
the box and ``sigma`` within ``[min_std, max_std] * width``, stretched with a widening box
(:mod:`devlearn.optimizers._bounds`).
Randomness: a ``torch.Generator`` seeded from the loop's generator (never ``torch.manual_seed``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal, NamedTuple

import numpy as np

from ..box import Box
from ..options import Range
from ..registry import optimizers
from ._bounds import follow_box, std_limits
from ._rng import torch_generator
from .base import Feedback, Optimizer


class PGPEStep(NamedTuple):
    d_mean: np.ndarray  # natural-gradient step direction for mu (before alpha_mu)
    d_std: np.ndarray  # natural-gradient step direction for sigma (before alpha_sigma)


def pgpe_natural_step(
    mean: np.ndarray,
    std: np.ndarray,
    plus: np.ndarray,
    minus: np.ndarray,
    r_plus: np.ndarray,
    r_minus: np.ndarray,
    baseline: float,
    best: float,
    *,
    normalization: Literal["sehnke", "none"] = "sehnke",
    positive_sigma: bool = True,
) -> PGPEStep:
    """The natural-gradient directions of one PGPE step (a pure function; torch autograd inside).

    ``plus``/``minus``: the evaluated pair members (P, d); ``r_plus``/``r_minus``: their rewards
    (P,); ``baseline`` b; ``best`` m, the best reward so far. Parameters with ``std == 0`` (frozen),
    or so small that ``std**2`` underflows, get zero steps.
    """
    import torch

    free = std**2 > np.finfo(float).tiny  # frozen, or so narrow that sigma^2 underflows: no step
    P = len(r_plus)
    r_plus = np.asarray(r_plus, dtype=float)
    r_minus = np.asarray(r_minus, dtype=float)
    r_pair = 0.5 * (r_plus + r_minus)
    if normalization == "sehnke":
        mean_norm = 2.0 * best - r_plus - r_minus  # 2m - r+ - r-  (>= 0)
        std_norm = best - baseline  # m - b
    else:
        mean_norm = np.full(P, 2.0)  # the unnormalised [S10] update: eps (r+ - r-) / 2
        std_norm = 1.0
    w_mean = np.divide(1.0, mean_norm, out=np.zeros(P), where=mean_norm > 0)
    adv_sigma = r_pair - baseline
    if positive_sigma:
        adv_sigma = np.maximum(adv_sigma, 0.0)
    w_sigma = adv_sigma / std_norm if std_norm > 0 else np.zeros(P)

    mu = torch.tensor(mean[free], dtype=torch.float64, requires_grad=True)
    sigma = torch.tensor(std[free], dtype=torch.float64, requires_grad=True)
    dist = torch.distributions.Normal(mu, sigma)
    logp_plus = dist.log_prob(torch.as_tensor(plus[:, free], dtype=torch.float64)).sum(dim=1)  # (P,)
    logp_minus = dist.log_prob(torch.as_tensor(minus[:, free], dtype=torch.float64)).sum(dim=1)
    t = lambda a: torch.as_tensor(a, dtype=torch.float64)  # noqa: E731
    # mean surrogate: sum_pairs w_p [(r+ - rbar) log p(theta+) + (r- - rbar) log p(theta-)] / P
    surrogate_mu = (t(w_mean) * (t(r_plus - r_pair) * logp_plus + t(r_minus - r_pair) * logp_minus)).sum() / P
    # sigma surrogate: sum_pairs w'_p (rbar - b) [log p(theta+) + log p(theta-)] / P
    surrogate_sigma = (t(w_sigma) * (logp_plus + logp_minus)).sum() / P
    (g_mu,) = torch.autograd.grad(surrogate_mu, mu, retain_graph=True)  # the log-probs are shared
    (g_sigma,) = torch.autograd.grad(surrogate_sigma, sigma)
    with torch.no_grad():
        nat_mu = sigma**2 * g_mu  # F_mu^-1 = sigma^2
        nat_sigma = sigma**2 / 2 * g_sigma  # F_sigma^-1 = sigma^2 / 2
    d_mean = np.zeros_like(mean, dtype=float)
    d_std = np.zeros_like(std, dtype=float)
    d_mean[free] = nat_mu.numpy()
    d_std[free] = nat_sigma.numpy()
    return PGPEStep(d_mean, d_std)


@dataclass(frozen=True)
class PGPEOptions:
    """Options of ``pgpe``.

    ``pairs``: symmetric pairs per ask (5, i.e. 10 rollouts per natural-gradient step). ``lr_mean``,
    ``lr_std``: alpha_mu and alpha_sigma. ``baseline_decay``: b <- decay b + (1 - decay) mean(r).
    ``normalization``: ``sehnke`` (scale-free, [S10]/PyBrain) or ``none``. ``positive_sigma``:
    sigma follows only pairs better than the baseline. ``sigma0``, ``min_std``, ``max_std``: initial
    standard deviation (also for a released parameter), floor and cap, as fractions of the width.
    ``widen``: how sigma follows a widening box (:mod:`devlearn.optimizers._bounds`, rule 3).
    ``x0``: the initial mean (None: the box's neutral point, :meth:`Optimizer.start_point`).
    An ask of an odd ``n`` candidates draws ``ceil(n/2)`` pairs and returns the first ``n``
    (``theta+`` first); the unpaired ``theta+`` takes no part in the gradient.
    """

    pairs: Annotated[int, Range(ge=1)] = 5
    lr_mean: Annotated[float, Range(gt=0, le=10)] = 0.2
    lr_std: Annotated[float, Range(gt=0, le=10)] = 0.2
    baseline_decay: Annotated[float, Range(ge=0, lt=1)] = 0.9
    normalization: Literal["sehnke", "none"] = "sehnke"
    positive_sigma: bool = True
    sigma0: float = 0.25
    min_std: float = 1e-6
    max_std: float = 1.0 / 3.0
    widen: Literal["scale", "keep"] = "scale"
    x0: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if not (0 < self.min_std <= self.sigma0 <= self.max_std):
            raise ValueError(
                f"need 0 < min_std <= sigma0 <= max_std, got {self.min_std}, {self.sigma0}, {self.max_std}"
            )


@optimizers.register("pgpe")
class PGPE(Optimizer):
    """PGPE (Sehnke et al. 2010): symmetric sampling, natural-gradient steps by torch autograd."""

    Options = PGPEOptions
    name = "pgpe"

    def __init__(self, dim, rng, options=None):
        super().__init__(dim, rng, options)
        self.torch_rng = torch_generator(rng, owner="optimizer 'pgpe'")
        self.mean: np.ndarray | None = None
        self.std: np.ndarray | None = None
        self.box: Box | None = None
        self.baseline: float | None = None
        self.best_reward = -np.inf

    def _state(self) -> tuple[np.ndarray, np.ndarray, Box]:
        """The search distribution and its box; the first ask sets them (tell before it is refused)."""
        if self.mean is None or self.std is None or self.box is None:
            raise RuntimeError("pgpe has no search distribution before its first ask")
        return self.mean, self.std, self.box

    def _ask(self, box: Box, n: int | None = None) -> np.ndarray:
        import torch

        o = self.options
        if self.mean is None:
            mean, std = self.start_point(box), o.sigma0 * box.width
        else:
            mean, std, previous = self._state()
            if box != previous:
                mean = box.clip(mean)
                std = follow_box(std, previous, box, o.sigma0, o.min_std, o.max_std, o.widen)
        self.mean, self.std, self.box = mean, std, box
        pairs = o.pairs if n is None else (n + 1) // 2
        z = torch.randn((pairs, self.dim), generator=self.torch_rng, dtype=torch.float64).numpy()
        eps = z * std  # eps ~ N(0, sigma^2)
        x = box.clip(np.vstack([mean + eps, mean - eps]))  # theta+ then theta-
        return x if n is None else x[:n]

    def next_batch_size(self) -> int | None:
        return 2 * self.options.pairs

    def recommendation(self) -> np.ndarray | None:
        """The distribution's mean mu (inside the box: every step clips it)."""
        return None if self.mean is None else self.mean.copy()

    def largest_batch(self) -> tuple[int, str | None]:
        return 2 * self.options.pairs, "pairs"

    def objectives_changed(self) -> None:
        """The baseline b and the best reward m are of the old task: both restart from the next batch."""
        self.baseline = None
        self.best_reward = -np.inf

    def _tell(self, feedback: Feedback) -> None:
        o = self.options
        P = (len(feedback) + 1) // 2  # theta+ rows; the complete pairs are the first len - P
        k = len(feedback) - P
        reward = -np.asarray(feedback.loss, dtype=float)
        self.best_reward = max(self.best_reward, float(reward.max()))  # m
        if self.baseline is None:
            self.baseline = float(reward.mean())
        if k == 0:  # a single theta+ carries no gradient
            return
        x = feedback.candidates
        mean, std, box = self._state()
        step = pgpe_natural_step(
            mean, std, x[:k], x[P:P + k], reward[:k], reward[P:P + k], self.baseline, self.best_reward,
            normalization=o.normalization, positive_sigma=o.positive_sigma,
        )
        self.mean = box.clip(mean + o.lr_mean * step.d_mean)
        self.std = std_limits(std + o.lr_std * step.d_std, box, o.min_std, o.max_std)
        self.baseline = o.baseline_decay * self.baseline + (1 - o.baseline_decay) * float(reward.mean())
