"""One root seed per run (with its ``run_key``); every stream derived from it by spawn key.

Streams are addressed, not counted: ``SeedSequence(entropy, spawn_key=(*run_key, stream, ...))``
equals the corresponding ``spawn()`` child but needs no counter, so a resumed run or a worker
process derives exactly the same seeds. Nothing here touches the global numpy RNG.

* the optimizer's generator: spawn key ``(*run_key, 0)``;
* evaluation ``index`` of iteration ``it``: spawn key ``(*run_key, 1, it, index)``.
"""

from __future__ import annotations

import numpy as np

OPTIMIZER_STREAM = 0
EVALUATION_STREAM = 1
MAX_SEED = 2**64 - 1  # a campaign's dataset stores the seed in a 64-bit column


def check_seed(seed: object, field: str) -> int:
    """``seed`` if it is an integer from 0 to :data:`MAX_SEED`, else a ConfigError naming ``field``:
    the one rule of a run's, a campaign's and an evaluation's seeds."""
    from .errors import ConfigError

    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= MAX_SEED:
        raise ConfigError(field, f"must be an integer from 0 to 2**64 - 1, got {seed!r}")
    return int(seed)


def optimizer_rng(seed: int, run_key: tuple[int, ...] = ()) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(*run_key, OPTIMIZER_STREAM)))


def evaluation_seeds(seed: int, iteration: int, n: int, run_key: tuple[int, ...] = ()) -> list[np.random.SeedSequence]:
    return [np.random.SeedSequence(seed, spawn_key=(*run_key, EVALUATION_STREAM, iteration, i)) for i in range(n)]
