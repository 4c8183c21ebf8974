"""Every subpackage of devlearn ships: pyproject.toml lists its packages by hand."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_every_subpackage_is_listed_in_pyproject():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "devlearn").rglob("__init__.py")
             if "__pycache__" not in p.parts}
    assert found <= listed, f"not in pyproject.toml's packages: {sorted(found - listed)}"


def test_torch_is_an_extra_and_pgpe_asks_for_it_in_one_line(monkeypatch):
    # torch from the registry pulls a CUDA build of several GB: the base install must not need it
    import sys
    import tomllib

    from devlearn.errors import ConfigError
    from devlearn.run import RunConfig, build

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert not any(d.split(">")[0].split("=")[0].strip() == "torch" for d in project["dependencies"])
    assert any(d.startswith("torch") for d in project["optional-dependencies"]["torch"])
    monkeypatch.setitem(sys.modules, "torch", None)  # import torch now raises ImportError
    with pytest.raises(ConfigError, match=r"optimizer 'pgpe'.*needs torch.*devlearn\[torch\]"):
        build(RunConfig(oracle="synthetic", optimizer="pgpe", iterations=1))


def test_import_devlearn_leaves_scipy_optimize_and_torch_unimported():
    # the CLI's start-up: scipy.optimize (devlearn.minimize's result class) is most of it, torch is an extra
    import subprocess
    import sys

    code = "import sys, devlearn, devlearn.cli; print('scipy.optimize' in sys.modules, 'torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False"]
