"""The memory a run's batches need, checked before the run writes anything.

A batch of ``n`` candidates of ``d`` parameters is held several times over while it is evaluated
and logged: the candidates array and its copies, the record of every rollout, the Python objects
of its log line and the JSON text of that line. Measured on this project (``synthetic`` runs,
d = 153, and ``function`` runs, d = 10, of 16,000 candidates a batch: peak resident memory), a
candidate costs about 4 kB plus 100 B per parameter (19 kB at d = 153).

**The rule.** The estimate for the optimizer's largest batch must fit in half the memory available
when the run is built; the other half is headroom for the oracle, its worker processes and the
rest of the machine. A batch over that is a :class:`~devlearn.errors.ConfigError` naming the option
that sets it and the largest batch that fits: a run that would die of ``MemoryError`` at its first
big batch, leaving a half-written directory behind, is refused before it starts. Available memory
is Linux's ``MemAvailable`` (free memory plus the cache the kernel can drop), else the free
physical pages ``os.sysconf`` reports, lowered to what a cgroup v2 limit leaves (a container);
when none of them is known the check is skipped.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .errors import ConfigError

BYTES_PER_CANDIDATE = 4096  # a rollout's record, its metrics and the per-candidate JSON around them
BYTES_PER_PARAMETER = 100  # the value in the array, as a Python float, as JSON text, each more than once
SHARE = 0.5  # of the available memory; the rest is headroom
BYTES_PER_LAYOUT_PARAMETER = 400  # a coordinate of a layout: its spec, its name and its bounds (measured: 353 B)


def available_memory() -> int | None:
    """Bytes of memory this process can take now (see the module docstring); None when unknown."""
    avail = _meminfo_available()
    if avail is None:
        try:
            avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (AttributeError, ValueError, OSError):
            avail = None
    left = _cgroup_left()
    if left is not None:
        avail = left if avail is None else min(avail, left)
    return avail


def _meminfo_available() -> int | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _cgroup_left(root: Path = Path("/sys/fs/cgroup")) -> int | None:
    try:
        limit = (root / "memory.max").read_text().strip()
        if limit == "max":
            return None
        return max(int(limit) - int((root / "memory.current").read_text().strip()), 0)
    except (OSError, ValueError):
        return None


def batch_bytes(n: int, dim: int) -> int:
    """The memory a batch of ``n`` candidates of ``dim`` parameters needs, by the rule above."""
    return n * (BYTES_PER_CANDIDATE + BYTES_PER_PARAMETER * dim)


def _size(b: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB", "EB"):
        if b < 1000 or unit == "EB":
            return f"{b:.3g} {unit}"
        b /= 1000
    raise AssertionError("unreachable")


def check_arrays(field: str, what: str, need: float, accepted: str | None = None) -> None:
    """Refuse arrays of about ``need`` bytes that an oracle or a primitive would allocate, when they do
    not fit in half the available memory: the rule of the batches (module docstring), for what an
    option other than the batch size makes large (a dimension, a time step, a number of basis
    functions). ``what`` says what the option asks (``dt=1e-09 asks 600,000,001 samples``); checked
    before the arrays exist, so a refusal allocates nothing."""
    avail = available_memory()
    if avail is None or need <= avail * SHARE:
        return
    raise ConfigError(field, f"{what}, about {_size(need)} of memory: more than half of the {_size(avail)} available",
                      accepted)


def check_batches(optimizer: Any, per_candidate: float = 0.0) -> None:
    """Refuse an optimizer whose largest batch (:meth:`~devlearn.optimizers.base.Optimizer.largest_batch`)
    does not fit in half the available memory (the rule of the module docstring); ``per_candidate``:
    the bytes the oracle's own arrays take per candidate of a batch (:attr:`Oracle.bytes_per_candidate`)."""
    largest = optimizer.largest_batch()
    avail = available_memory()
    if largest is None or avail is None:
        return
    n, option = largest
    dim = optimizer.dim
    need, limit = batch_bytes(n, dim) + int(n * per_candidate), int(avail * SHARE)
    if need <= limit:
        return
    oracle = f" + {_size(per_candidate)} of the oracle's arrays" if per_candidate else ""
    field = f"optimizer {optimizer.name!r}" + (f" option {option!r}" if option else "")
    setting = f"{option}={getattr(optimizer.options, option)}" if option and hasattr(optimizer.options, option) else \
        "its batch size"
    raise ConfigError(field, f"{setting} asks batches of {n:,} candidates x {dim} parameters, about {_size(need)} "
                      f"of memory ({_size(BYTES_PER_CANDIDATE)} + {BYTES_PER_PARAMETER} B per parameter{oracle}, per "
                      f"candidate): more than half of the {_size(avail)} available",
                      f"batches of at most {limit // (need // n):,} candidates")


__all__ = ["BYTES_PER_CANDIDATE", "BYTES_PER_LAYOUT_PARAMETER", "BYTES_PER_PARAMETER", "SHARE", "available_memory",
           "batch_bytes", "check_arrays", "check_batches"]
