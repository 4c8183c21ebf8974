"""What produced a result: versions, git commit, machine (recorded in every run manifest)."""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import json
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

LIBRARIES = ("numpy", "mujoco", "cma", "nevergrad", "torch", "pandas", "pyarrow", "scipy", "dask", "distributed", "loky")


def _version(dist: str) -> str | None:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return None


@functools.cache
def git_commit() -> str | None:
    """The commit of the devlearn source tree, if it is a git checkout (with ``-dirty`` if modified).

    Read once per process, at its first manifest: a campaign that runs for hours keeps running the
    code it imported, so a commit made meanwhile must not be credited with its later runs."""
    root = Path(__file__).resolve().parent.parent
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5)
        if commit.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5)
        return commit.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


@functools.cache
def cpu_model() -> str | None:
    """The CPU's model name (Linux's ``/proc/cpuinfo``, else the platform's word for it, else None).

    Records are exact under one devlearn and one MuJoCo on one CPU model: another model's vector
    paths round differently in the last digits, and a chaotic rollout grows them."""
    info = Path("/proc/cpuinfo")
    lines = info.read_text(errors="replace").splitlines() if info.is_file() else []
    names = [line.split(":", 1)[1].strip() for line in lines if line.lower().startswith("model name")]
    return (names[0] if names else None) or platform.processor() or None


def provenance() -> dict[str, Any]:
    from . import __version__

    return {
        "devlearn": __version__,
        "git_commit": git_commit(),
        "python": sys.version.split()[0],
        "libraries": {name: _version(name) for name in LIBRARIES},
        "machine": {"platform": platform.platform(), "processor": platform.machine(), "node": platform.node(),
                    "cpu": cpu_model()},
    }


def config_hash(config: dict[str, Any]) -> str:
    """A stable hash of a JSON-able config (sorted keys)."""
    blob = json.dumps(config, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:16]
