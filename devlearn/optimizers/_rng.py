"""Picklable random sources built on the loop's ``numpy.random.Generator``.

Third-party optimizers each want randomness in their own form; devlearn hands every one of them a
source derived from the single Generator the loop gives the optimizer, so a run is reproducible from
its seed, resumes identically from a pickle, and never reads or reseeds a global RNG:

* pycma: ``CMAOptions['randn']`` -- :class:`GeneratorRandn` (pycma calls ``randn(lam, N)``). With a
  ``randn`` other than ``np.random.randn`` pycma does not seed ``np.random`` (``seed=nan`` also
  skips its seeding code altogether);
* nevergrad: ``parametrization.random_state`` -- :func:`random_state`, a legacy ``RandomState``
  seeded from the Generator (nevergrad's optimizers draw from the parametrization's state);
* torch: :func:`torch_generator`, a ``torch.Generator`` seeded from the Generator (never
  ``torch.manual_seed``, which seeds torch's global default generator).
"""

from __future__ import annotations

import numpy as np


class GeneratorRandn:
    """``randn(*shape)`` drawing standard normals from a ``numpy.random.Generator``.

    An instance pickles with its generator, so an optimizer holding it resumes to the same draws.
    """

    def __init__(self, rng: np.random.Generator):
        self.rng = rng

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)

    def __repr__(self) -> str:  # pycma prints its options
        return f"GeneratorRandn({type(self.rng.bit_generator).__name__})"


def child_seed(rng: np.random.Generator) -> int:
    """A 63-bit integer seed drawn from ``rng`` (advances it by one draw)."""
    return int(rng.integers(0, 2**63 - 1))


def random_state(rng: np.random.Generator) -> np.random.RandomState:
    """A legacy ``RandomState`` (nevergrad's currency) seeded from ``rng``."""
    return np.random.RandomState(np.random.MT19937(np.random.SeedSequence(child_seed(rng))))


def require_torch(owner: str):
    """The ``torch`` module, or one ``ConfigError`` saying how to install it: torch is an extra
    (``devlearn[torch]``), since the registry's build pulls several GB of CUDA libraries."""
    try:
        import torch
    except ImportError:
        from ..errors import ConfigError

        raise ConfigError(owner, "needs torch, which is not installed", 'pip install "devlearn[torch]"') from None
    return torch


def torch_generator(rng: np.random.Generator, owner: str = "torch"):
    """A CPU ``torch.Generator`` seeded from ``rng``."""
    torch = require_torch(owner)

    gen = torch.Generator(device="cpu")
    gen.manual_seed(child_seed(rng))
    return gen
