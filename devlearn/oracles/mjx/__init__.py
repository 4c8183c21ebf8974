"""The batched MJX backend of the MuJoCo oracles (oracle option ``backend="mjx"``).

Every rollout of a block steps in lockstep on a JAX device (:mod:`.device`: ``jax.vmap`` over
worlds, ``lax.scan`` over control chunks), with the in-loop feedback -- the trolley's one-way
drive, the grips that let go, the fall and divergence masks -- computed there as array operations.
The recorded sensors then go through the robot's own task and hooks on the host (:mod:`.replay`),
so the fall rule, the metrics and the records are those of the CPU oracle, read from MJX's sensors.

MJX is an optional dependency (``pip install 'devlearn[mjx]'``): :func:`require` turns its absence
into one :class:`~devlearn.errors.ConfigError` line.
"""

from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path

from ...errors import ConfigError

INSTALL = "pip install 'devlearn[mjx]' (jax and mujoco-mjx, the version of mujoco)"


def require() -> None:
    """Import JAX and MJX, or raise one ConfigError line saying what to install: the CPU oracle
    needs neither, so their absence only matters once the backend is asked for. MJX prints a line
    on stdout for each missing optional Warp package when imported; stdout carries devlearn's
    results, so the import is silenced."""
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            import jax  # noqa: F401
            from mujoco import mjx  # noqa: F401
    except ImportError as exc:
        raise ConfigError("oracle option backend='mjx'", f"needs JAX and MJX ({exc.name or exc} is not installed)",
                          INSTALL) from None


def require_gpu() -> None:
    """:func:`require`, and a GPU that JAX can use, or one ConfigError line: without one, JAX runs
    MJX on the CPU, 20-40 times slower than the CPU oracle (``benchmarks/results/gpu.md``), which a
    request for the GPU must not do silently."""
    require()
    import jax

    try:
        gpus = jax.devices("gpu")
    except RuntimeError:  # JAX raises when no backend of that platform is installed or initialises
        gpus = []
    if not gpus:
        found = ", ".join(sorted({d.platform for d in jax.devices()}))
        raise ConfigError("--backend gpu", f"JAX finds no GPU (its devices: {found})",
                          "a machine with a GPU and JAX's CUDA wheels (pip install 'jax[cuda12]'), or --backend mjx "
                          "to run MJX on this machine's CPU")


def cache_dir() -> Path:
    """Where JAX keeps the compiled device programs between processes: ``JAX_COMPILATION_CACHE_DIR``
    when the user set it (JAX's own variable), else ``devlearn/jax`` under the user's cache
    (``XDG_CACHE_HOME``, by default ``~/.cache``)."""
    own = os.environ.get("JAX_COMPILATION_CACHE_DIR")
    if own:
        return Path(own)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "devlearn" / "jax"


def use_compilation_cache() -> Path:
    """Turn on JAX's persistent compilation cache in :func:`cache_dir`, before the first program
    compiles: compiling Acroban's program costs minutes on a CPU and tens of seconds on a GPU, and
    without the cache every process, every worker and every campaign resumed compiles it again.
    The programs compile in seconds or more, over JAX's default threshold of 1 s, so every one
    is kept; a directory that cannot be made is one ConfigError line."""
    import jax

    path = cache_dir()
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError("JAX_COMPILATION_CACHE_DIR", f"cannot make {path} ({exc.strerror})",
                          "a writable directory for the compiled device programs") from None
    if jax.config.jax_compilation_cache_dir != str(path):
        jax.config.update("jax_compilation_cache_dir", str(path))
    return path
