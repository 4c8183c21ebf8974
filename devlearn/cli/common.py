"""Argument helpers shared by sub-commands."""

from __future__ import annotations

import argparse

from ..errors import ConfigError
from ..options import parse_pairs

DEFAULT_ORACLE = "acroban"  # the main job; every command defaults to it
BACKENDS = ("cpu", "mjx", "gpu")
GPU_BLOCK = 16384  # worlds per MJX block on a GPU: the largest block benchmarks/gpu_speed.py measures
BACKEND_HELP = ("where the rollouts step: cpu (MuJoCo's own batch, the reference), mjx (MJX on JAX's default "
                "device), gpu (MJX on a GPU, refused where JAX finds none, in blocks of up to 16,384 worlds)")


def add_component_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--oracle", default=DEFAULT_ORACLE, help="oracle name (see devlearn list)")
    p.add_argument("--oracle-opt", action="append", metavar="KEY=VALUE", default=[], help="oracle option (repeatable)")


def opts(values: list[str], field: str) -> dict[str, str]:
    return parse_pairs(values, field)


def add_backend_arg(p: argparse.ArgumentParser, help_extra: str = "") -> None:
    p.add_argument("--backend", choices=BACKENDS, default=None,
                   help=BACKEND_HELP + help_extra + "; default: the oracle's (cpu)")


def has_backend(oracle: str) -> bool:
    """Whether oracle ``oracle`` steps rollouts that a backend could move (it has a ``backend`` option)."""
    import dataclasses

    from ..registry import oracles

    options = oracles.get(oracle).Options
    return dataclasses.is_dataclass(options) and any(f.name == "backend" for f in dataclasses.fields(options))


def backend_options(backend: str | None, oracle_options: dict[str, str], oracle: str | None = None) -> dict[str, str]:
    """``oracle_options`` (from ``--oracle-opt``) with the oracle options ``--backend`` stands for:
    ``backend`` (``gpu`` is MJX) and, for ``gpu``, ``max_block`` (a GPU wants thousands of worlds
    per block; an ``--oracle-opt max_block`` wins). An ``--oracle-opt backend`` that disagrees is
    one ConfigError line: the two would otherwise silently pick one. An ``oracle`` without rollouts
    to move (``synthetic``, ``arm``, ``function``: numpy on the CPU) runs on the CPU anyway: ``cpu``
    changes nothing there, ``mjx`` and ``gpu`` are refused for what they are (installing JAX would
    not help)."""
    if backend is None:
        return oracle_options
    if oracle is not None and not has_backend(oracle):
        if backend == "cpu":
            return oracle_options
        raise ConfigError("--backend", f"{backend}: oracle {oracle!r} computes in numpy on the CPU, with no MuJoCo "
                          "rollout to step on MJX or a GPU", "cpu (its default), or a MuJoCo oracle (acroban, mjcf)")
    engine = "mjx" if backend == "gpu" else backend
    given = oracle_options.get("backend")
    if given is not None and given != engine:
        raise ConfigError("--backend", f"{backend} disagrees with --oracle-opt backend={given}", "one of the two")
    if backend == "gpu":
        from ..oracles.mjx import require_gpu

        require_gpu()
        return {"max_block": str(GPU_BLOCK), **oracle_options, "backend": engine}
    return {**oracle_options, "backend": engine}
