"""The plugin how-tos in docs/ are true: their code is the plugin packages in tests/plugins/, which
install as separate distributions and are discovered through entry points."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PLUGINS = ROOT / "tests" / "plugins"


@pytest.mark.parametrize("doc", ["plugin-schedule.md", "plugin-optimizer.md"])
def test_docs_show_exactly_the_plugin_code(doc):
    text = (ROOT / "docs" / doc).read_text()
    blocks = re.findall(r"```(?:python|toml)\n# file: (\S+)\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 2
    for path, code in blocks:
        assert (ROOT / path).read_text() == code, f"{doc} is out of date with {path}"


@pytest.fixture(scope="module")
def plugin_path(tmp_path_factory):
    target = tmp_path_factory.mktemp("site")
    for pkg in ("devlearn-step-schedule", "devlearn-one-plus-one"):
        subprocess.run(
            [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
             "--target", str(target), str(PLUGINS / pkg)],
            check=True, capture_output=True, text=True,
        )
    return target


def _devlearn(args, plugin_path, **kw):
    env = {**os.environ, "PYTHONPATH": str(plugin_path)}
    return subprocess.run([sys.executable, "-m", "devlearn", *args], env=env, capture_output=True, text=True,
                          cwd=plugin_path, **kw)


@pytest.mark.slow
def test_installed_plugins_are_listed_and_usable(plugin_path, tmp_path):
    listing = _devlearn(["list"], plugin_path)
    assert listing.returncode == 0, listing.stderr
    assert re.search(r"one-plus-one .*\[plugin: devlearn-one-plus-one\]", listing.stdout)
    assert re.search(r"step .*\[plugin: devlearn-step-schedule\]", listing.stdout)
    out = tmp_path / "run"
    res = _devlearn(["run", "--oracle", "synthetic", "--optimizer", "one-plus-one", "--optimizer-opt", "batch_size=8",
                     "--schedule", "step", "--schedule-opt", "every=5", "--schedule-opt", "size=0.5", "--iterations", "20",
                     "--no-progress", "--out", str(out)], plugin_path)
    assert res.returncode == 0, res.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["evaluations"] == 21 * 8
    assert summary["psi_final"] == pytest.approx(0.5 * (21 // 5))


def test_plugin_options_are_strict(plugin_path, tmp_path):
    res = _devlearn(["run", "--oracle", "synthetic", "--optimizer", "one-plus-one", "--optimizer-opt", "sigma=0.1",
                     "--iterations", "2", "--out", str(tmp_path / "r")], plugin_path)
    assert res.returncode == 2
    assert "accepted: batch_size, sigma0" in res.stderr
    assert not (tmp_path / "r").exists()
    res = _devlearn(["run", "--oracle", "synthetic", "--schedule", "step", "--schedule-opt", "every=0",
                     "--iterations", "2", "--out", str(tmp_path / "r")], plugin_path)  # a plugin's declared range
    assert res.returncode == 2
    assert "schedule 'step' option 'every': must be >= 1 (iterations), got 0" in res.stderr
    assert not (tmp_path / "r").exists()
