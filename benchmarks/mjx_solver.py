"""MJX's solver settings for a batch: each variant's time and what it changes in the distribution of
records, read against the CPU oracle's own sensitivity (distributions, never gait by gait).

Under ``vmap`` a block pays for its slowest world: MJX's Newton loop runs until every world has
converged, and its line search is a fixed scan of ``ls_iterations`` steps in every Newton
iteration. The model's settings are the CPU's (50 iterations, 20 line-search iterations,
tolerance 1e-8, a tolerance below float32's resolution). Each variant of ``--variants``
(``iterations,ls_iterations,tolerance``) runs the same ``--n`` gaits (case-1 and case-3 gaits at
psi 2, one Generator seeded with ``--seed``) in blocks of ``--block`` on JAX's default device, after
one compilation (timed apart); the CPU oracle runs them twice, as they are and with every
parameter multiplied by ``1 + --perturb z`` (z standard normal): that spread is the gaits' own
sensitivity, the scale any backend's difference is read against.

Per variant: the compilation, the device time per block (best of ``--repeat``), the distance
difference against the CPU oracle of the gaits standing on both (median and p95, mm) and the gaits
that fall on one side only. The rule, fixed before any variant ran: a variant is *acceptable* when
its median and p95 differences are at most 1.25 times the model's settings' and it flips at most 2
falls more; the cheapest acceptable variant is the one to make the default.

    python benchmarks/mjx_solver.py [--n 48] [--t-end 2] [--block 16] [--out FILE]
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
from devlearn.evaluation import Status
from devlearn.maturation import MotorSpace, get_case
from devlearn.oracles.acroban import AcrobanOracle

DEFAULT_VARIANTS = ["model", "10,10,1e-6", "6,6,1e-6", "4,4,1e-5", "2,4,1e-5"]


def _parse(variant: str) -> dict | None:
    if variant == "model":
        return None
    it, ls, tol = variant.split(",")
    return {"iterations": int(it), "ls_iterations": int(ls), "tolerance": float(tol)}


def _gaits(oracle: AcrobanOracle, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    half = n // 2
    boxes = [MotorSpace(oracle.layout, get_case(c)).box(2.0) for c in ("case1", "case3")]
    return np.vstack([rng.uniform(b.low, b.up, size=(k, oracle.layout.dim)) for b, k in zip(boxes, (half, n - half))])


def _read(records) -> tuple[np.ndarray, np.ndarray]:
    return (np.array([r.fitness for r in records], dtype=float),
            np.array([r.status is not Status.OK for r in records]))


def _against(ref: tuple[np.ndarray, np.ndarray], other: tuple[np.ndarray, np.ndarray]) -> tuple[float, float, int]:
    """Median and p95 |distance difference| (mm) of the gaits standing on both, and the falls on one side only."""
    (f0, fell0), (f1, fell1) = ref, other
    both = ~fell0 & ~fell1
    d = np.abs(f1[both] - f0[both]) * 1000
    if not d.size:
        return math.nan, math.nan, int((fell0 != fell1).sum())
    return float(np.median(d)), float(np.percentile(d, 95)), int((fell0 != fell1).sum())


def time_and_read(prog, compiled, blocks: np.ndarray, curve, repeat: int, n: int,
                  ref: tuple[np.ndarray, np.ndarray]) -> tuple[float, float, float, float, int]:
    """A device program's compilation (s, its first block), its device time per block (s, the best
    of ``repeat`` passes over ``blocks``), and its first ``n`` records read against the CPU's ``ref``
    (:func:`_against`)."""
    import jax

    from devlearn.oracles.mjx.scoring import records

    t = time.perf_counter()
    jax.block_until_ready(prog.launch_params(blocks[0], curve, scored=True))
    compile_s = time.perf_counter() - t
    out, best = [], math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        arrays = [prog.launch_params(b, curve, scored=True) for b in blocks]
        jax.block_until_ready(arrays)
        best = min(best, (time.perf_counter() - t) / len(blocks))
    for a in arrays:
        out += records(compiled, prog.fetch(a))
    return (compile_s, best, *_against(ref, _read(out[:n])))


def acceptable(base: tuple[float, float, float, int], median: float, p95: float, flips: int) -> bool:
    """The rule fixed before any variant ran: median and p95 differences at most 1.25 times the
    reference setting's (``base``: its time, median, p95, flips), at most 2 falls flipped more."""
    return median <= 1.25 * base[1] and p95 <= 1.25 * base[2] and flips <= base[3] + 2


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--variants", nargs="+", default=DEFAULT_VARIANTS)
    ap.add_argument("--n", type=int, default=48)
    ap.add_argument("--t-end", type=float, default=2.0)
    ap.add_argument("--block", type=int, default=16, help="worlds per block (16 on JAX's CPU backend)")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--perturb", type=float, default=1e-6)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out")
    args = ap.parse_args()
    rep = Report("mjx_solver.py")

    import jax

    from devlearn.oracles.mjx import use_compilation_cache
    from devlearn.oracles.mjx.device import DeviceProgram
    from devlearn.oracles.mjx.targets import device_curve

    use_compilation_cache()
    cpu = AcrobanOracle({"t_end": args.t_end, "threads": 1})
    mjx = AcrobanOracle({"t_end": args.t_end, "backend": "mjx", "max_block": args.block})
    x = _gaits(cpu, args.n, args.seed)
    seeds = [np.random.SeedSequence(i) for i in range(args.n)]
    ref = _read(cpu.evaluate(x, seeds))
    z = np.random.default_rng(args.seed + 1).standard_normal(x.shape)
    xp = x * (1 + args.perturb * z)  # as gpu_equivalence.py's --perturb: a period stays positive
    own = _against(ref, _read(cpu.evaluate(xp, seeds)))
    rep.say(f"jax {jax.__version__} on {jax.default_backend()}; {args.n} gaits (case 1 and case 3 at psi 2) of "
            f"{args.t_end:g} s in blocks of {args.block}; the CPU oracle falls on {int(ref[1].sum())}")
    rep.say(f"the CPU oracle against itself at a {args.perturb:g} perturbation: median {own[0]:.3f} mm, p95 {own[1]:.3f} mm, "
            f"{own[2]} falls flipped")
    rep.say("")
    rep.say("| variant (iterations, ls_iterations, tolerance) | compile (s) | device per block (s) | x model's time | "
            "median vs CPU (mm) | p95 vs CPU (mm) | falls on one side | acceptable |")
    rep.say("|---|---|---|---|---|---|---|---|")
    curve = device_curve(mjx.primitive)
    assert curve is not None
    pad = -(-args.n // args.block) * args.block
    xb = np.vstack([x, np.repeat(x[:1], pad - args.n, axis=0)]).reshape(-1, args.block, x.shape[1])
    base = None
    for variant in args.variants:
        prog = DeviceProgram(mjx.compiled, solver=_parse(variant))
        compile_s, best, med, p95, flips = time_and_read(prog, mjx.compiled, xb, curve, args.repeat, args.n, ref)
        if base is None:
            base = (best, med, p95, flips)
        ok = acceptable(base, med, p95, flips)
        s = prog.solver
        rep.say(f"| {s['iterations']}, {s['ls_iterations']}, {s['tolerance']:g} | {compile_s:.0f} | {best:.2f} | "
                f"{best / base[0]:.2f} | {med:.3f} | {p95:.3f} | {flips} | {'yes' if ok else 'no'} |")
    rep.save(args.out)


if __name__ == "__main__":
    main()
