"""``devlearn render``: a video (MP4/GIF) or still (PNG) of a candidate, or the interactive viewer."""

from __future__ import annotations

import os

from .. import registry
from ..errors import ConfigError
from ..storage import dumps
from .common import add_component_args, opts


def add_parser(sub) -> None:
    p = sub.add_parser("render", help="render a candidate's rollout to MP4/GIF/PNG, or open the viewer")
    add_component_args(p)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--params", help="a JSON file (list or {'params': [...]}) or a run directory (its best)")
    src.add_argument("--neutral", action="store_true", help="every joint at its neutral angle, no motion")
    dst = p.add_mutually_exclusive_group(required=True)
    dst.add_argument("--out", help="output file: .mp4, .gif, or .png (one still at --time)")
    dst.add_argument("--viewer", action="store_true", help="replay in MuJoCo's interactive viewer (needs a display)")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--fps", type=int, default=30)
    p.add_argument("--camera", default=None, help="a camera of the model (default: a free camera following the CoM)")
    p.add_argument("--time", type=float, default=0.0, help="time (s) of the still for a .png")
    p.set_defaults(func=main)


def offscreen_backend(find_library=None) -> str:
    """MuJoCo's offscreen GL backend: ``MUJOCO_GL`` if set, else EGL, else OSMesa where only it exists."""
    if os.environ.get("MUJOCO_GL"):
        return os.environ["MUJOCO_GL"]
    if find_library is None:
        from ctypes.util import find_library
    if find_library("EGL"):
        return "egl"
    if find_library("OSMesa"):
        return "osmesa"
    return "egl"  # neither found: EGL's own error message names what is missing


def main(args) -> int:
    if not args.viewer:
        os.environ["MUJOCO_GL"] = offscreen_backend()  # before mujoco is imported
    from ..render import View, render, view_interactive
    from .evaluate_cmd import load_params

    oracle = registry.oracles.get(args.oracle)(opts(args.oracle_opt, "--oracle-opt"))
    if not hasattr(oracle, "compiled"):
        raise ConfigError("--oracle", f"{args.oracle!r} is not a MuJoCo oracle: nothing to render", "acroban, mjcf")
    x = oracle.layout.neutral() if args.neutral else load_params(args.params)
    if args.viewer:
        record = view_interactive(oracle, x)
    else:
        record = render(oracle, x, args.out, View(args.width, args.height, args.fps, args.camera), time=args.time)
        print(f"wrote {args.out}")
    print(dumps({"oracle": args.oracle, **record.to_json()}, indent=2))
    return 0
