"""``devlearn render``: a video (MP4/GIF) or still (PNG) of a candidate, or the interactive viewer."""

from __future__ import annotations

import os

from .. import registry
from ..errors import ConfigError
from ..storage import dumps
from .common import add_component_args, opts

EXAMPLE = """example:
  devlearn render --params models/acroban/gaits/walk.json --out walk.mp4
  devlearn render --params runs/quickstart --out best.png --time 4.5"""
GL_BACKENDS = ("egl", "osmesa", "glfw")
_GL_LIBRARY = {"egl": "EGL", "osmesa": "OSMesa"}


def add_parser(sub) -> None:
    p = sub.add_parser("render", help="render a candidate's rollout to MP4/GIF/PNG, or open the viewer",
                       description="Render a candidate's rollout offscreen (MUJOCO_GL: egl, or osmesa) or replay "
                                   "it in MuJoCo's viewer.", epilog=EXAMPLE)
    add_component_args(p)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--params", help="a JSON file (list or {'params': [...]}) or a run directory (its best)")
    src.add_argument("--neutral", action="store_true", help="every joint at its neutral angle, no motion")
    dst = p.add_mutually_exclusive_group(required=True)
    dst.add_argument("--out", help="output file: .mp4, .gif, or .png (one still at --time)")
    dst.add_argument("--viewer", action="store_true", help="replay in MuJoCo's interactive viewer (needs a display)")
    p.add_argument("--width", type=int, default=640, help="frame width in pixels (16 to 4096)")
    p.add_argument("--height", type=int, default=480, help="frame height in pixels (16 to 4096)")
    p.add_argument("--fps", type=int, default=30, help="frames per second of a video (1 to 240)")
    p.add_argument("--camera", default=None, help="a camera of the model (default: a free camera following the CoM)")
    p.add_argument("--time", type=float, default=None, help="time (s) of the still for a .png (default: 0)")
    p.add_argument("--strip", type=int, default=None, metavar="N",
                   help="a .png of N stills side by side, from the start to the end (or the fall), labelled with "
                        "time and distance")
    p.set_defaults(func=main)


def offscreen_backend(find_library=None) -> str:
    """MuJoCo's offscreen GL backend: ``MUJOCO_GL`` if set, else EGL, else OSMesa where only it exists.

    An unknown ``MUJOCO_GL``, or one whose library is not installed, is a :class:`ConfigError`: MuJoCo
    itself would fail later with a traceback."""
    if find_library is None:
        from ctypes.util import find_library
    chosen = os.environ.get("MUJOCO_GL", "").lower()
    if chosen:
        if chosen not in GL_BACKENDS:
            raise ConfigError("MUJOCO_GL", f"unknown backend {chosen!r}", GL_BACKENDS)
        lib = _GL_LIBRARY.get(chosen)
        if lib is not None and not find_library(lib):
            hint = ("apt-get install libosmesa6, or MUJOCO_GL=egl" if chosen == "osmesa"
                    else "install libEGL (Mesa), or MUJOCO_GL=osmesa")
            raise ConfigError("MUJOCO_GL", f"{chosen} needs the {lib} library, which is not installed", hint)
        return chosen
    if find_library("EGL"):
        return "egl"
    if find_library("OSMesa"):
        return "osmesa"
    return "egl"  # neither found: EGL's own error message names what is missing


def main(args) -> int:
    from ..render import View

    view = View(args.width, args.height, args.fps, args.camera)  # checked before anything is simulated
    if args.time is not None and (args.viewer or not args.out.lower().endswith(".png")):
        raise ConfigError("--time", "only picks the still of a .png", "--out FILE.png, or no --time")
    if not args.viewer:
        os.environ["MUJOCO_GL"] = offscreen_backend()  # before mujoco is imported
    from ..render import render, render_strip, view_interactive
    from .evaluate_cmd import checked_params

    oracle = registry.oracles.get(args.oracle)(opts(args.oracle_opt, "--oracle-opt"))
    if not hasattr(oracle, "compiled"):
        raise ConfigError("--oracle", f"{args.oracle!r} is not a MuJoCo oracle: nothing to render", "acroban, mjcf")
    x = oracle.layout.neutral() if args.neutral else checked_params(oracle.layout, args.params)
    if args.viewer:
        record = view_interactive(oracle, x)
    elif args.strip is not None:
        record = render_strip(oracle, x, args.out, args.strip, view)
        print(f"wrote {args.out}")
    else:
        record = render(oracle, x, args.out, view, time=args.time)
        print(f"wrote {args.out}")
    print(dumps({"oracle": args.oracle, **record.to_json()}, indent=2))
    return 0
