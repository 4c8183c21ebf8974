"""devlearn render: offscreen stills and videos of the oracle's own rollout.

Rendering runs in a subprocess with ``MUJOCO_GL=egl``: the GL backend is fixed when mujoco is first
imported, and other tests import it without one."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

pytestmark = pytest.mark.slow  # offscreen rendering of whole rollouts

ENV = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}


def _can_render() -> bool:
    probe = ("import mujoco; m = mujoco.MjModel.from_xml_string(\"<mujoco><worldbody><geom size='1'/>"
             "</worldbody></mujoco>\"); r = mujoco.Renderer(m, 16, 16); r.close()")
    return subprocess.run([sys.executable, "-c", probe], env=ENV, capture_output=True).returncode == 0


needs_gl = pytest.mark.skipif(not _can_render(), reason="no offscreen OpenGL (MUJOCO_GL=egl or osmesa)")


def devlearn(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "devlearn", *args], env=ENV, capture_output=True, text=True)


def test_frames_cover_the_rollout_and_hold_after_a_fall():
    from devlearn.render import frame_steps

    full = frame_steps(4500, 4500, 0.002, 30)
    assert full[0] == 0 and full[-1] == round(269 / 30 / 0.002) and len(full) == 270  # 9 s at 30 fps
    fell = frame_steps(4500, 1000, 0.002, 30)
    assert fell[-1] == 1250 and np.all(np.diff(fell) >= 0)  # 0.5 s held after the fall at step 1000


@needs_gl
def test_render_still_and_gif(tmp_path):
    import imageio.v2 as imageio

    png = tmp_path / "still.png"
    run = devlearn("render", "--neutral", "--oracle-opt", "t_end=0.2", "--out", str(png),
                   "--width", "160", "--height", "120")
    assert run.returncode == 0, run.stderr
    img = imageio.imread(png)
    assert img.shape == (120, 160, 3) and img.std() > 5  # not a blank frame
    gif = tmp_path / "clip.gif"
    run = devlearn("render", "--neutral", "--oracle-opt", "t_end=0.2", "--out", str(gif),
                   "--width", "64", "--height", "48", "--fps", "20")
    assert run.returncode == 0, run.stderr
    assert len(imageio.mimread(gif)) == 14  # 0.2 s, then the 0.5 s settle time the oracle checks, at 20 fps
    record = json.loads(run.stdout.split("\n", 1)[1])
    assert record["status"] == "ok" and record["sim_time"] == pytest.approx(0.2)


@needs_gl
def test_render_strip_tiles_stills_of_the_whole_rollout(tmp_path):
    import imageio.v2 as imageio

    png = tmp_path / "strip.png"
    run = devlearn("render", "--neutral", "--oracle-opt", "t_end=0.3", "--out", str(png), "--strip", "4",
                   "--width", "120", "--height", "100")
    assert run.returncode == 0, run.stderr
    img = imageio.imread(png)
    assert img.shape == (100, 4 * 120, 3)
    tiles = img.reshape(100, 4, 120, 3)
    assert all(tiles[:, k].std() > 5 for k in range(4))  # four drawn frames, none blank
    bad = devlearn("render", "--neutral", "--oracle-opt", "t_end=0.3", "--out", str(tmp_path / "s.gif"), "--strip", "3")
    assert bad.returncode == 2 and ".png" in bad.stderr


def test_render_rejects_unknown_format(tmp_path):
    from devlearn.cli import main

    assert main(["render", "--neutral", "--oracle-opt", "t_end=0.1", "--out", str(tmp_path / "x.avi")]) == 2


def test_offscreen_backend_prefers_egl_then_osmesa(monkeypatch):
    from devlearn.cli.render_cmd import offscreen_backend

    monkeypatch.delenv("MUJOCO_GL", raising=False)
    assert offscreen_backend(lambda name: "lib" if name in ("EGL", "OSMesa") else None) == "egl"
    assert offscreen_backend(lambda name: "lib" if name == "OSMesa" else None) == "osmesa"
    monkeypatch.setenv("MUJOCO_GL", "glfw")
    assert offscreen_backend(lambda name: None) == "glfw"
