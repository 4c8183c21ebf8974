"""The MJX backend's block before and after its host work moved to the device, timed in one run.

*Before*: the servo targets computed on the host (the CPU primitive, candidate by candidate) and
shipped dense, every step's sensors shipped back, scored on the host by the robot's hooks
(``mjx_scoring = "trace"``). *After*: the parameters shipped, the targets and the scores computed
in the program (:mod:`devlearn.oracles.mjx.targets`, :mod:`devlearn.oracles.mjx.scoring`). Both
programs are compiled first (not timed); then each path's block, best of ``--repeat``, split into
host work before the device, the device, and host work after it, and the ratio of the totals.

On JAX's CPU backend the device's stepping dominates (about 0.6 ms per world-step), so the ratio
there shows that the new path costs nothing, not what it saves on a GPU, where the device's time
per block is milliseconds and the host's work was the bottleneck (``benchmarks/gpu_check.py``
measures that on a lent machine).

    python benchmarks/mjx_paths.py [--batch 8] [--t-end 0.5] [--repeat 3] [--out FILE]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from benchmarks._report import Report
from devlearn.maturation import MotorSpace, get_case
from devlearn.oracles.acroban import AcrobanOracle


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--t-end", type=float, default=0.5)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out")
    args = ap.parse_args()
    rep = Report("mjx_paths.py")

    import jax

    from devlearn.oracles.mjx.backend import program
    from devlearn.oracles.mjx.replay import score
    from devlearn.oracles.mjx.scoring import records
    from devlearn.oracles.mjx.targets import device_curve
    from devlearn.oracles.rollout_options import RolloutOptions

    oracle = AcrobanOracle({"t_end": args.t_end, "backend": "mjx", "max_block": args.batch})
    robot = oracle.compiled
    box = MotorSpace(oracle.layout, get_case("case1")).box(2.0)
    x = np.random.default_rng(0).uniform(box.low, box.up, size=(args.batch, oracle.layout.dim))
    prog, curve = program(robot, oracle.options.part(RolloutOptions).mjx_solver), device_curve(oracle.primitive)
    assert curve is not None
    rep.say(f"jax {jax.__version__} on {jax.default_backend()}; a block of {args.batch} rollouts of {args.t_end:g} s "
            f"({robot.n_steps} steps)")

    def before() -> tuple[float, float, float]:
        t0 = time.perf_counter()
        targets = oracle.targets(x)
        t1 = time.perf_counter()
        arrays = jax.block_until_ready(prog.launch(targets, scored=False))
        t2 = time.perf_counter()
        score(robot, prog.fetch(arrays))
        return t1 - t0, t2 - t1, time.perf_counter() - t2

    def after() -> tuple[float, float, float]:
        t0 = time.perf_counter()
        p = np.asarray(x, dtype=prog.dtype)
        t1 = time.perf_counter()
        arrays = jax.block_until_ready(prog.launch_params(p, curve, scored=True))
        t2 = time.perf_counter()
        records(robot, prog.fetch(arrays))
        return t1 - t0, t2 - t1, time.perf_counter() - t2

    for name, path in (("before", before), ("after", after)):
        t = time.perf_counter()
        path()
        rep.say(f"{name}: compiled and ran once in {time.perf_counter() - t:.1f} s")
    rep.say("")
    rep.say("| path | host before (s) | device (s) | host after: transfer and scoring (s) | total (s) |")
    rep.say("|---|---|---|---|---|")
    totals = {}
    for name, path in (("before", before), ("after", after)):
        best = (math.inf, math.inf, math.inf)
        for _ in range(args.repeat):
            parts = path()
            if sum(parts) < sum(best):
                best = parts
        totals[name] = sum(best)
        rep.say(f"| {name} | {best[0]:.4f} | {best[1]:.3f} | {best[2]:.4f} | {sum(best):.3f} |")
    rep.say("")
    rep.say(f"after / before: {totals['after'] / totals['before']:.3f} of the time (best of {args.repeat} each, one run)")
    rep.save(args.out)


if __name__ == "__main__":
    main()
