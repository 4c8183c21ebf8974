"""One root seed per run (with its ``run_key``); every stream derived from it by spawn key.

Streams are addressed, not counted: ``SeedSequence(entropy, spawn_key=(*run_key, stream, ...))``
equals the corresponding ``spawn()`` child but needs no counter, so a resumed run or a worker
process derives exactly the same seeds. Nothing here touches the global numpy RNG.

* the optimizer's generator: spawn key ``(*run_key, 0)``;
* evaluation ``index`` of iteration ``it``: spawn key ``(*run_key, 1, it, index)``;
* the rollout noise of an evaluation (:mod:`devlearn.oracles.noise`), one stream per kind: its
  seed's own spawn key followed by ``(ROLLOUT_NOISE, kind)``. A fixed word rather than a count, so
  that any other use of an evaluation's key (the ``function`` oracles draw from it directly) cannot
  collide with it.
* re-evaluation rollout ``k`` of point ``p`` (its index in
  :data:`devlearn.campaign.analysis.POINTS`) under the condition labelled ``label``: the oracle's
  seed ``(*run_key, 2, stable_hash(label), p, k)``, the parameter jitter's ``(*run_key, 3,
  stable_hash(label), p, k)``. Addressed by the label, not by the condition's position, so that
  adding a condition changes no other condition's rows; the jitter has a stream of its own, so it
  never shares bits with the noise an oracle draws from its seed (or its seed's children).
"""

from __future__ import annotations

import hashlib

import numpy as np

OPTIMIZER_STREAM = 0
EVALUATION_STREAM = 1
ROLLOUT_NOISE = 0x6E6F6973  # "nois": the spawn-key word of a rollout's noise under an evaluation's key
REEVALUATION_STREAM = 2
JITTER_STREAM = 3


def stable_hash(text: str) -> int:
    """A 32-bit hash of ``text`` that is the same in every process and version (Python's ``hash``
    of a string is salted per process): the first 4 bytes of its SHA-256, big-endian."""
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:4], "big")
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


def rollout_noise_rng(seed: np.random.SeedSequence, kind: int) -> np.random.Generator:
    """The generator of one kind of rollout noise of the evaluation seeded by ``seed``: its child
    ``(*seed.spawn_key, ROLLOUT_NOISE, kind)``, addressed, so it needs no spawn counter."""
    child = np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, ROLLOUT_NOISE, kind),
                                   pool_size=seed.pool_size)
    return np.random.default_rng(child)
def reevaluation_seed(seed: int, run_key: tuple[int, ...], label: str, point: int, k: int) -> np.random.SeedSequence:
    """The oracle's seed of re-evaluation rollout ``k`` of point ``point`` under condition ``label``."""
    return np.random.SeedSequence(seed, spawn_key=(*run_key, REEVALUATION_STREAM, stable_hash(label), point, k))


def jitter_rng(seed: int, run_key: tuple[int, ...], label: str, point: int, k: int) -> np.random.Generator:
    """The generator of that rollout's parameter jitter (a stream apart from the oracle's seed)."""
    return np.random.default_rng(np.random.SeedSequence(
        seed, spawn_key=(*run_key, JITTER_STREAM, stable_hash(label), point, k)))
