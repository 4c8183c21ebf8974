"""Render a candidate's rollout offscreen (MP4, GIF or a PNG still) or replay it in MuJoCo's viewer.

The rollout is the oracle's own (:meth:`~devlearn.oracles.mujoco_oracle.MujocoOracle.replay`, the positions
recorded), so the video shows exactly what was evaluated: trolley feedback, hands letting go, the
fall that ended it. Frames are drawn with ``mujoco.Renderer`` (offscreen: set ``MUJOCO_GL=egl``, or
``osmesa`` where EGL is missing, before mujoco is imported; the CLI defaults to EGL), shadows off
(they cost most of a frame's time), and encoded with imageio
(``imageio-ffmpeg`` for MP4). The default camera follows the robot's centre of mass from the side.
"""

from __future__ import annotations

import math
from collections.abc import Generator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import ConfigError, DevlearnError
from .evaluation import Evaluation

FORMATS = (".mp4", ".gif", ".png")
MAX_SIZE = 4096  # pixels a side: larger offscreen buffers fail in the GL driver, not with a message
MAX_FPS = 240


@dataclass(frozen=True)
class View:
    """Frame size, rate and camera: a model camera by name, or a free camera following the CoM.

    The free camera's ``distance`` (m) defaults to :func:`camera_distance` of the model, so that a
    robot of any size fills the frame."""

    width: int = 640
    height: int = 480
    fps: int = 30
    camera: str | None = None
    distance: float | None = None
    azimuth: float = 135.0
    elevation: float = -12.0

    def __post_init__(self) -> None:
        for name, value, high in (("--width", self.width, MAX_SIZE), ("--height", self.height, MAX_SIZE),
                                  ("--fps", self.fps, MAX_FPS)):
            low = 1 if name == "--fps" else 16
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise ConfigError(name, f"must be an integer from {low} to {high}, got {value!r}")


def replay(oracle, params: np.ndarray) -> tuple[Evaluation, np.ndarray]:
    """The oracle's rollout of one candidate: its record and the positions of every physics step."""
    return oracle.replay(params)


def frame_steps(n_steps: int, simulated: int, dt: float, fps: int, hold: float = 0.5) -> np.ndarray:
    """Physics step shown by each frame: up to the end of the simulation, plus ``hold`` s after a fall."""
    last = min(n_steps - 1, simulated + int(round(hold / dt)))
    t = np.arange(0.0, (last + 1) * dt, 1.0 / fps)
    return np.minimum(np.round(t / dt).astype(int), last)


def camera_distance(model) -> float:
    """1.75 x the model's extent (``stat.extent``, half its bounding box): 1.5 m on Acroban."""
    return 1.75 * float(model.stat.extent)


def view_camera(model, data, view: View, root_body: int, standing_height: float):
    """The MuJoCo camera of ``view`` and its per-frame update (None for a fixed model camera): a free
    camera follows the CoM of ``root_body``'s tree; shared by the renderer and the Gymnasium env."""
    import mujoco

    cam = mujoco.MjvCamera()
    if view.camera is not None:
        names = [model.camera(i).name for i in range(model.ncam)]
        if view.camera not in names:
            raise ConfigError("--camera", f"the model has no camera {view.camera!r}", names or "no cameras")
        cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        cam.fixedcamid = model.camera(view.camera).id
        return cam, None
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance = camera_distance(model) if view.distance is None else view.distance
    cam.azimuth, cam.elevation = view.azimuth, view.elevation
    floor = 2.0 / 3.0 * standing_height  # a fallen robot stays framed, not filmed from the floor

    def follow():
        cam.lookat[:] = data.subtree_com[root_body]
        cam.lookat[2] = max(cam.lookat[2], floor)
    return cam, follow


def frames(oracle, qpos: np.ndarray, steps: np.ndarray, view: View) -> Generator[tuple[int, np.ndarray, float], None, None]:
    """Draw the recorded positions ``qpos`` at ``steps``: yields (step, RGB frame, CoM x in m)."""
    import mujoco

    model = oracle.model
    model.vis.quality.shadowsize = 0
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, view.width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, view.height)
    data = mujoco.MjData(model)
    root = int(model.body_rootid[model.jnt_bodyid[model.actuator_trnid[oracle.compiled.servo_actuators[0], 0]]])
    cam, follow = view_camera(model, data, view, root, oracle.compiled.standing_height)
    try:
        renderer = mujoco.Renderer(model, view.height, view.width)
    except Exception as exc:  # noqa: BLE001 - no GL context: the backend's library or driver is missing
        raise DevlearnError(f"offscreen rendering could not start ({type(exc).__name__}: {exc}); "
                            "try MUJOCO_GL=egl or MUJOCO_GL=osmesa") from None
    try:
        for s in steps:
            data.qpos[:] = qpos[s]
            mujoco.mj_forward(model, data)
            if follow is not None:
                follow()
            renderer.update_scene(data, cam)
            yield int(s), renderer.render(), float(data.subtree_com[root, 0])
    finally:
        renderer.close()


def render(oracle, params: np.ndarray, out: str | Path, view: View = View(), time: float | None = None) -> Evaluation:
    """Write ``out`` (.mp4, .gif, or .png: one still at ``time`` s) of the candidate's rollout."""
    import imageio.v2 as imageio

    out = Path(out)
    if out.suffix.lower() not in FORMATS:
        raise ConfigError("--out", f"unknown format {out.suffix!r}", list(FORMATS))
    if time is not None and not (math.isfinite(time) and time >= 0):
        raise ConfigError("--time", f"must be a time >= 0 s within the rollout, got {time}")
    record, qpos = replay(oracle, params)
    dt = oracle.model.opt.timestep
    if time is not None and time > (len(qpos) - 1) * dt:
        raise ConfigError("--time", f"{time:g} s is after the rollout's end", f"0 to {(len(qpos) - 1) * dt:g} s")
    steps = frame_steps(len(qpos), int(record.sim_time / dt), dt, view.fps)
    if out.suffix.lower() == ".png":
        steps = np.array([min(int(round((time or 0.0) / dt)), len(qpos) - 1)])
    out.parent.mkdir(parents=True, exist_ok=True)
    drawn = frames(oracle, qpos, steps, view)
    if out.suffix.lower() == ".png":
        imageio.imwrite(out, next(drawn)[1])
        drawn.close()
        return record
    writer = (imageio.get_writer(out, fps=view.fps, codec="libx264", quality=7, macro_block_size=8)
              if out.suffix.lower() == ".mp4" else imageio.get_writer(out, mode="I", duration=1000 / view.fps, loop=0))
    try:
        for _, frame, _ in drawn:
            writer.append_data(frame)
    finally:
        writer.close()
    return record


def view_interactive(oracle, params: np.ndarray, speed: float = 1.0) -> Evaluation:
    """Replay the rollout in MuJoCo's interactive viewer (needs a display), in real time."""
    import time as _time

    import mujoco
    import mujoco.viewer

    record, qpos = replay(oracle, params)
    model = oracle.model
    data = mujoco.MjData(model)
    dt = model.opt.timestep
    try:
        viewer = mujoco.viewer.launch_passive(model, data)
    except Exception as exc:  # no display, or no GLFW
        raise ConfigError("--viewer", f"MuJoCo's viewer could not open ({exc}); render to a file with --out") from None
    with viewer:
        step = 0
        t0 = _time.perf_counter()
        while viewer.is_running() and step < len(qpos):
            data.qpos[:] = qpos[step]
            mujoco.mj_forward(model, data)
            viewer.sync()
            step = int((_time.perf_counter() - t0) * speed / dt)
    return record


def render_strip(oracle, params: np.ndarray, out: str | Path, frames_: int = 8, view: View = View(320, 360)) -> Evaluation:
    """Write ``out`` (.png): ``frames_`` stills of the rollout at even times from 0 to its end (the
    fall, when it fell), side by side, each labelled with its time and how far the CoM has moved
    forwards -- a gait read at a glance."""
    import imageio.v2 as imageio

    out = Path(out)
    if out.suffix.lower() != ".png":
        raise ConfigError("--out", f"a strip is a .png, got {out.suffix!r}", [".png"])
    if frames_ < 1:
        raise ConfigError("--strip", f"needs at least one frame, got {frames_}")
    record, qpos = replay(oracle, params)
    dt = oracle.model.opt.timestep
    last = min(len(qpos) - 1, int(round(record.sim_time / dt)))
    tiles, x0 = [], None
    for s, frame, x in frames(oracle, qpos, np.linspace(0, last, frames_).round().astype(int), view):
        x0 = x if x0 is None else x0
        tiles.append(_label(frame.copy(), f"{s * dt:.1f} s  {100 * (x - x0):+.0f} cm"))
    out.parent.mkdir(parents=True, exist_ok=True)
    imageio.imwrite(out, np.concatenate(tiles, axis=1))
    return record


def _label(frame: np.ndarray, text: str) -> np.ndarray:
    """``frame`` with ``text`` drawn in its top-left corner (matplotlib's text rendering)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    h, w = frame.shape[:2]
    fig = Figure(figsize=(w / 100, h / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    fig.figimage(frame, 0, 0, origin="upper")
    fig.text(0.04, 0.93, text, fontsize=14, color="black", backgroundcolor=(1, 1, 1, 0.7))
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()
