"""What the MJX backend costs against the CPU oracle measured in the same run: rollouts/s per batch
size, the paper's single run and the 5-case x 10-seed Fig. 7 campaign.

1. The CPU baseline: ``--cpu-n`` full rollouts (``t_end`` plus the settle time) of case-1 gaits at
   psi = 2 (they move and none falls) through the ``acroban`` oracle on every CPU of this host
   (``backend="cpu"``, ``threads=0``), best of ``--repeat``: rollouts/s.
2. MJX (``DeviceProgram``, on JAX's default device: the GPU where one is installed) for each batch
   size of ``--sizes``: the first call's time (compilation + one block), then the device time of a
   block, best of ``--repeat`` (waits on the device's arrays, leaves out the transfer and the host's
   scoring), and with ``--end-to-end`` the oracle's ``evaluate`` of a block (targets, transfer,
   host scoring) once. Every rollout of a block is a full rollout whether it falls or not: the
   device masks a fallen world, it does not skip it.
3. Projections from those timings, beside the CPU's: the paper's run (200 rollouts, then 300
   iterations of 30, sequential: blocks of 256 and 32) and the Fig. 7 campaign of 50 runs stepped
   in lockstep (iteration 0: 50 x 200 = 10,000 in a block of 12,288; then 300 iterations of
   50 x 30 = 1,500 in a block of 1,536: ``bucket``'s ladder), and the same 50 runs one after the other (no lockstep).
   Each block size a projection needs and ``--sizes`` lacks is left out, said so.

``--impl jax warp`` times MJX's MuJoCo Warp implementation beside its JAX one (needs mujoco-warp
matching the installed mujoco; otherwise that line says why it did not run). ``--budget-s`` stops
starting new sizes once the run has taken that long, so a lent machine's time is not overrun; the
lines are printed as they come.

    python benchmarks/gpu_speed.py [--sizes 32 256 1536 12288] [--impl jax] [--end-to-end] [--out FILE]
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

PAPER_RUN = ((1, 200), (300, 30))  # (iterations, rollouts each) of one run
CAMPAIGN_RUNS = 50  # 5 cases x 10 seeds


def _gaits(oracle: AcrobanOracle, n: int, seed: int = 0) -> np.ndarray:
    box = MotorSpace(oracle.layout, get_case("case1")).box(2.0)
    return np.random.default_rng(seed).uniform(box.low, box.up, size=(n, oracle.layout.dim))


def _cpu_rate(n: int, repeat: int) -> float:
    oracle = AcrobanOracle({"threads": 0})
    x = _gaits(oracle, n)
    seeds = [np.random.SeedSequence(i) for i in range(n)]
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        oracle.evaluate(x, seeds)
        best = min(best, time.perf_counter() - t)
    return n / best


def _block_of(n: int) -> int:
    from devlearn.oracles.mjx.device import bucket

    return bucket(n)


def _cost(impl: str, device_s: dict[tuple[str, int], float], plan: tuple[tuple[int, int], ...],
          runs: int = 1) -> float | None:
    """Device seconds of ``runs`` runs of ``plan`` stepped in lockstep (None: a block size was not timed)."""
    total = 0.0
    for iterations, rollouts in plan:
        block = _block_of(rollouts * runs)
        if (impl, block) not in device_s:
            return None
        total += iterations * device_s[impl, block]
    return total


def _projections(rep: Report, impl: str, device_s: dict[tuple[str, int], float], cpu: float) -> None:
    """The paper's run and the Fig. 7 campaign on the device, beside this host's CPUs."""
    one = _cost(impl, device_s, PAPER_RUN)
    lock = _cost(impl, device_s, PAPER_RUN, CAMPAIGN_RUNS)
    cpu_run = sum(i * r for i, r in PAPER_RUN) / cpu
    rows = (("the paper's run (9,200 rollouts, 301 sequential batches)", one, cpu_run),
            (f"Fig. 7, {CAMPAIGN_RUNS} runs one after the other", None if one is None else CAMPAIGN_RUNS * one,
             CAMPAIGN_RUNS * cpu_run),
            (f"Fig. 7, {CAMPAIGN_RUNS} runs in lockstep (blocks of {_block_of(10_000):,} then {_block_of(1_500):,})", lock,
             CAMPAIGN_RUNS * cpu_run))
    for what, s, c in rows:
        rep.say(f"{impl}: {what}: " + (f"{s / 60:.1f} min on the device vs {c / 60:.1f} min on this host's CPUs "
                                       f"({c / s:.1f}x)" if s is not None else "needs a block size --sizes lacks"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 256, 1536, 12288],
                    help="batch sizes (add 64 128 512 1024 4096 8192 for the whole curve)")
    ap.add_argument("--impl", nargs="+", default=["jax"], choices=["jax", "warp"])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--cpu-n", type=int, default=60)
    ap.add_argument("--t-end", type=float, default=9.0, help="s per rollout (9: the paper's)")
    ap.add_argument("--end-to-end", action="store_true", help="also time the oracle's evaluate of a block")
    ap.add_argument("--budget-s", type=float, default=math.inf, help="start no new size after this many seconds")
    ap.add_argument("--out")
    args = ap.parse_args()
    rep = Report("gpu_speed.py")
    start = time.perf_counter()

    import jax
    import mujoco

    from devlearn.oracles.mjx.device import DeviceProgram
    from devlearn.oracles.mjx.replay import score

    rep.say(f"jax {jax.__version__} on {jax.default_backend()} ({jax.devices()[0].device_kind}), mujoco "
            f"{mujoco.__version__}, t_end {args.t_end} s")
    if args.t_end != 9.0:
        rep.say("(the CPU baseline and the projections are for full 9 s rollouts only when --t-end is 9)")
    cpu = _cpu_rate(args.cpu_n, args.repeat)
    rep.say(f"CPU oracle, every CPU of this host: {cpu:.2f} rollouts/s ({args.cpu_n} rollouts, best of {args.repeat})")
    rep.say()
    rep.say("| impl | batch | first call (s) | device time per block (s) | rollouts/s | x CPU | end to end (s) |")
    rep.say("|---|---|---|---|---|---|---|")
    oracle = AcrobanOracle({"t_end": args.t_end, "backend": "mjx", "max_block": max(args.sizes)})
    base = oracle.targets(_gaits(oracle, 64, seed=1))
    device_s: dict[tuple[str, int], float] = {}
    for impl in args.impl:
        try:
            prog = DeviceProgram(oracle.compiled, impl=impl)
        except Exception as exc:  # noqa: BLE001 - an implementation this install cannot run: say why, go on
            rep.say(f"| {impl} | - | not run: {type(exc).__name__}: {str(exc).splitlines()[0]} | | | | |")
            continue
        for size in args.sizes:
            if time.perf_counter() - start > args.budget_s:
                rep.say(f"| {impl} | {size} | not run: --budget-s {args.budget_s:g} reached | | | | |")
                continue
            targets = np.resize(base, (size, *base.shape[1:]))
            t = time.perf_counter()
            jax.block_until_ready(prog.launch(targets))
            first = time.perf_counter() - t
            best = math.inf
            for _ in range(args.repeat):
                t = time.perf_counter()
                jax.block_until_ready(prog.launch(targets))
                best = min(best, time.perf_counter() - t)
            device_s[impl, size] = best
            e2e = ""
            if args.end_to_end and impl == "jax":
                t = time.perf_counter()
                score(oracle.compiled, prog.run(targets))
                e2e = f"{time.perf_counter() - t:.2f}"
            rep.say(f"| {impl} | {size} | {first:.1f} | {best:.3f} | {size / best:.1f} | {size / best / cpu:.2f} | {e2e} |")

    rep.say()
    for impl in args.impl:
        _projections(rep, impl, device_s, cpu)
    rep.say("(projections: device time of full-length blocks only; the loop's own work between batches, the "
            "transfer and the host's scoring are not in them -- --end-to-end shows the last two)")
    rep.save(args.out)


if __name__ == "__main__":
    main()
