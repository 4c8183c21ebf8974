"""Does the MJX backend score gaits as the CPU oracle does? The same gaits through both, paired.

For each maturation case, ``--n`` gaits drawn uniformly in the case's box at ``--psi`` (one
``numpy`` Generator seeded with ``--seed``) -- or, with ``--gaits DIR ...``, the best gait of every
run of those campaign directories (``runs/*/best.json``: gaits that walk, where random ones move a
few cm at most), labelled by the run's case -- plus the neutral gait (the standing drift), go through
the ``acroban`` oracle with ``backend="cpu"`` (the reference) and ``backend="mjx"`` in float32,
every gait of the run in one MJX block (one compilation). With ``--x64`` they also go through MJX
in float64 (JAX's x64 on): MJX-f64 against CPU is what MJX's own contact and solver code changes,
MJX-f32 against MJX-f64 what float32 changes. Each pass runs in a process of its own (x64 is a
process-wide switch). On JAX's CPU backend use ``--block 16``: blocks of 128 and 256 worlds
stopped making progress on this machine (every XLA thread waiting, after 1-2 min of work), blocks
of 8 to 16 ran.

With ``--perturb EPS ...`` the CPU oracle also scores every gait with its parameters multiplied by
``1 + EPS z`` (z standard normal, one draw from ``--seed`` for every EPS): the gaits' own
sensitivity, against which a backend's differences are read. A gait a hill-climber has pushed to
the edge of falling can change its outcome for a perturbation far below any modelling choice.
These passes run in this process (the CPU oracle is cheap), after the others or on the records of
``--from-json``.

Per case and pair of backends it prints: the gaits that fall on each side and on one side only,
and for the gaits that stay up on both the paired distance difference (median, p95 of its absolute
value, and its median signed value, in mm). The last lines give the standing drift of the neutral
gait on each backend and the wall time of each pass (on this machine's CPU; MJX on a JAX CPU
backend is not a GPU timing: ``benchmarks/gpu_speed.py`` measures that).

    python benchmarks/gpu_equivalence.py [--n 200] [--psi 2] [--x64] [--out FILE] [--json FILE]
    python benchmarks/gpu_equivalence.py --gaits out/ooc-paper out/ooc-tip [--x64] [--perturb 1e-7 1e-5] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from benchmarks._report import Report
from devlearn.evaluation import Evaluation
from devlearn.maturation import MotorSpace, get_case
from devlearn.oracles.acroban import AcrobanOracle

CASES = ("case1", "case2", "case3", "case4", "none")


def gaits(oracle: AcrobanOracle, n: int, psi: float, seed: int) -> tuple[np.ndarray, list[str]]:
    """``n`` gaits per case drawn in its box at ``psi``, then the neutral gait; and each one's case."""
    rng = np.random.default_rng(seed)
    rows, labels = [], []
    for case in CASES:
        box = MotorSpace(oracle.layout, get_case(case)).box(psi)
        rows.append(rng.uniform(box.low, box.up, size=(n, oracle.layout.dim)))
        labels += [case] * n
    rows.append(MotorSpace(oracle.layout, get_case("case1")).box(psi).neutral[None])
    labels.append("neutral")
    return np.concatenate(rows), labels


def best_gaits(oracle: AcrobanOracle, directories: list[str]) -> tuple[np.ndarray, list[str]]:
    """The best gait of every run in the campaign ``directories`` (sorted by run id), then the
    neutral gait; and each one's case. A run directory without a ``best.json`` is skipped."""
    rows, labels = [], []
    for d in directories:
        runs = sorted(Path(d, "runs").glob("*/best.json"))
        if not runs:
            raise SystemExit(f"gpu_equivalence.py: --gaits {d}: no runs/*/best.json (a campaign directory?)")
        for best in runs:
            params = np.asarray(json.loads(best.read_text())["params"], float)
            if params.shape != (oracle.layout.dim,):
                raise SystemExit(f"gpu_equivalence.py: {best}: {params.size} parameters, the acroban oracle takes "
                                 f"{oracle.layout.dim}")
            rows.append(params)
            labels.append(json.loads((best.parent / "manifest.json").read_text())["config"]["case"])
    rows.append(MotorSpace(oracle.layout, get_case("case1")).box(0.0).neutral)
    labels.append("neutral")
    return np.array(rows), labels


def drawn_again(oracle: AcrobanOracle, draws: list[dict]) -> tuple[np.ndarray, list[str]]:
    """The random gaits of ``draws`` (each a ``--n``, ``--psi``, ``--seed`` of one file), in turn,
    then one neutral gait: the gaits a pooled comparison of random gaits was made on."""
    parts = [gaits(oracle, int(w["n"]), float(w["psi"]), int(w["seed"])) for w in draws]
    x = np.concatenate([p[0][:-1] for p in parts] + [parts[0][0][-1:]])
    return x, [c for p in parts for c in p[1][:-1]] + ["neutral"]


def merged(saved: list[dict]) -> dict:
    """Several ``--json`` files as one: their gaits and records in turn, each file's neutral gait
    dropped but the first's, which ends the whole; a pass counts where every file has it (times added)."""
    if len(saved) == 1:
        return saved[0]
    if all("params" in d for d in saved):
        gaits_of: dict = {"params": [x for d in saved for x in d["params"][:-1]] + [saved[0]["params"][-1]]}
    elif all("draws" in d for d in saved):
        gaits_of = {"draws": [w for d in saved for w in d["draws"]]}
    else:
        raise SystemExit("gpu_equivalence.py: --from-json: pooling needs files that say what their gaits are "
                         "(their parameters or their draws: written by this version)")
    names = [k for k in saved[0]["records"] if all(k in d["records"] for d in saved)]
    body = [slice(0, len(d["cases"]) - 1) for d in saved]  # each file ends with its neutral gait
    return {
        "cases": [c for d, b in zip(saved, body) for c in d["cases"][b]] + ["neutral"],
        **gaits_of,
        "records": {k: [r for d, b in zip(saved, body) for r in d["records"][k][b]] + [saved[0]["records"][k][-1]]
                    for k in names},
        "neutral": {k: saved[0]["neutral"].get(k, {}) for k in names},
        "times": {k: sum(d["times"].get(k, 0.0) for d in saved) for k in names},
    }


def evaluate(options: dict, x: np.ndarray) -> tuple[list[Evaluation], float]:
    """The records of ``x`` on the oracle of ``options``, and the wall time it took (compilation included)."""
    oracle = AcrobanOracle(options)
    seeds = [np.random.SeedSequence(i) for i in range(len(x))]
    t = time.perf_counter()
    records = oracle.evaluate(x, seeds)
    return records, time.perf_counter() - t


def compare(a: list[Evaluation], b: list[Evaluation]) -> dict[str, float]:
    """Falls on each side and the paired distance differences (b - a, mm) of the gaits up on both."""
    fa = np.array([r.outcome == "fell" for r in a])
    fb = np.array([r.outcome == "fell" for r in b])
    up = np.array([r.ok and q.ok for r, q in zip(a, b)])
    d = np.array([q.fitness - r.fitness for r, q in zip(a, b)])[up] * 1000.0
    dv = [r.outcome == "diverged" or q.outcome == "diverged" for r, q in zip(a, b)]
    both = fa & fb
    dt = np.abs(np.array([q.sim_time - r.sim_time for r, q in zip(a, b)])[both]) * 1000.0
    dfall = np.abs(np.array([q.fitness - r.fitness for r, q in zip(a, b)])[both]) * 1000.0
    return {"n": len(a), "falls_a": int(fa.sum()), "falls_b": int(fb.sum()), "only_a": int((fa & ~fb).sum()),
            "only_b": int((fb & ~fa).sum()), "diverged": int(sum(dv)), "up_both": int(up.sum()),
            "median_abs_mm": float(np.median(np.abs(d))) if d.size else float("nan"),
            "p95_abs_mm": float(np.percentile(np.abs(d), 95)) if d.size else float("nan"),
            "median_mm": float(np.median(d)) if d.size else float("nan"),
            "max_abs_mm": float(np.max(np.abs(d))) if d.size else float("nan"),
            "fell_both": int(both.sum()),
            "fall_time_median_ms": float(np.median(dt)) if dt.size else float("nan"),
            "fall_time_p95_ms": float(np.percentile(dt, 95)) if dt.size else float("nan"),
            "fall_distance_median_mm": float(np.median(dfall)) if dfall.size else float("nan")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=200, help="gaits per case (target 200)")
    ap.add_argument("--psi", type=float, default=2.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--t-end", type=float, default=9.0)
    ap.add_argument("--x64", action="store_true", help="also run MJX in float64 (attributes the differences)")
    ap.add_argument("--out", help="write the report here too")
    ap.add_argument("--json", help="write every record's outcome and distance here (after every pass)")
    ap.add_argument("--block", type=int, default=0,
                    help="MJX block size (0: every gait in one block; 16 on JAX's CPU backend, see the docstring)")
    ap.add_argument("--gaits", nargs="+", metavar="DIR",
                    help="campaign directories: their runs' best gaits instead of random ones (--n, --psi unused)")
    ap.add_argument("--perturb", type=float, nargs="+", default=[], metavar="EPS",
                    help="also the CPU oracle on the parameters times (1 + EPS z): the gaits' own sensitivity")
    ap.add_argument("--only", choices=["cpu", "mjx-f32", "mjx-f64"], help=argparse.SUPPRESS)
    ap.add_argument("--from-json", nargs="+", metavar="FILE",
                    help="make the tables from the records of earlier --json files instead of rolling out (their "
                    "gaits too, where they hold them); several are pooled, e.g. the chunks of one comparison run "
                    "with --n 50 and --seed 0, 1, 2, 3")
    args = ap.parse_args()
    rep = Report("gpu_equivalence.py")

    base = {"t_end": args.t_end}
    cpu_oracle = AcrobanOracle(base)
    earlier = merged([json.loads(Path(f).read_text()) for f in args.from_json]) if args.from_json else None
    if earlier is not None and "params" in earlier:  # the gaits it holds: no campaign directory needed
        x, labels = np.array(earlier["params"], float), list(earlier["cases"])
    elif earlier is not None and "draws" in earlier:  # random gaits: drawn again, exactly
        x, labels = drawn_again(cpu_oracle, earlier["draws"])
    elif args.gaits:
        x, labels = best_gaits(cpu_oracle, args.gaits)
    else:
        x, labels = gaits(cpu_oracle, args.n, args.psi, args.seed)
    # a campaign's gaits are kept (the campaign may be gone); random ones by their draw (regenerated exactly)
    origin = ({"params": x.tolist()} if args.gaits or (earlier is not None and "params" in earlier)
              else {"draws": earlier["draws"] if earlier is not None and "draws" in earlier
                    else [{"n": args.n, "psi": args.psi, "seed": args.seed}]})
    passes: dict[str, list[Evaluation]] = {}
    times: dict[str, float] = {}

    def dump() -> None:  # after every pass, so an interrupted run keeps what it measured
        if args.json:
            Path(args.json).write_text(json.dumps({
                "times": times, "cases": labels, **origin,
                "records": {k: [[r.outcome, None if math.isnan(r.fitness) else r.fitness, r.sim_time] for r in v]
                            for k, v in passes.items()},
                "neutral": {k: dict(v[-1].metrics) for k, v in passes.items()}}, indent=1))

    if args.only:  # one pass, in its own process: the parent reads its records back
        if args.only == "mjx-f64":
            import jax

            jax.config.update("jax_enable_x64", True)
        options = base if args.only == "cpu" else {**base, "backend": "mjx", "max_block": args.block or len(x)}
        passes[args.only], times[args.only] = evaluate(options, x)
        dump()
        return
    if args.from_json:
        saved = {**{k: v for k, v in (earlier or {}).items() if k not in ("params", "draws")}, **origin}
    else:
        saved = {"times": {}, "cases": labels, **origin, "records": {}, "neutral": {}}
        for name in ("cpu", "mjx-f32", *(("mjx-f64",) if args.x64 else ())):
            part = Path(tempfile.mkdtemp()) / f"{name}.json"
            subprocess.run([sys.executable, __file__, "--only", name, "--json", str(part), "--n", str(args.n),
                            "--psi", str(args.psi), "--seed", str(args.seed), "--t-end", str(args.t_end),
                            "--block", str(args.block), *(["--gaits", *args.gaits] if args.gaits else [])], check=True)
            got = json.loads(part.read_text())
            for key in ("times", "records", "neutral"):
                saved[key].update(got[key])
            if args.json:
                Path(args.json).write_text(json.dumps(saved, indent=1))
    if saved["cases"] != labels:
        raise SystemExit(f"gpu_equivalence.py: --from-json {' '.join(args.from_json)}: its gaits are not these "
                         "(give the --gaits or --n, --psi and --seed it was made with)")
    z = np.random.default_rng(args.seed).standard_normal(x.shape)  # one direction, every scale
    for eps in args.perturb:
        name = f"cpu~{eps:g}"
        if name not in saved["records"]:
            recs, saved["times"][name] = evaluate(base, x * (1.0 + eps * z))
            saved["records"][name] = [[r.outcome, None if math.isnan(r.fitness) else r.fitness, r.sim_time] for r in recs]
            saved["neutral"][name] = dict(recs[-1].metrics)
    if args.perturb and args.json:
        Path(args.json).write_text(json.dumps(saved, indent=1))
    times, labels = saved["times"], saved["cases"]
    passes = {k: [Evaluation(math.nan if f is None else f, o, t) for o, f, t in v] for k, v in saved["records"].items()}
    passes = {k: v[:-1] + [Evaluation(v[-1].fitness, v[-1].outcome, v[-1].sim_time, saved["neutral"].get(k, {}))]
              for k, v in passes.items()}
    lab = np.array(labels)

    pairs = [("cpu", "mjx-f32")] + ([("cpu", "mjx-f64"), ("mjx-f64", "mjx-f32")] if "mjx-f64" in passes else [])
    pairs += [("cpu", name) for name in passes if name.startswith("cpu~")]
    if args.from_json and ("params" in (earlier or {}) or "draws" in (earlier or {})):
        drawn = f"the gaits of {', '.join(args.from_json)} ({len(x) - 1})"
    elif args.gaits:
        drawn = f"the best gaits of the runs of {', '.join(args.gaits)} ({len(x) - 1})"
    else:
        drawn = f"{args.n} gaits per case at psi {args.psi} (seed {args.seed})"
    rep.say(f"{drawn}, t_end {args.t_end} s; "
            "differences b - a of the distance (mm) of the gaits up on both sides; of the fall time (ms) and the "
            "distance at the fall (mm) of those that fell on both")
    rep.say()
    rep.say("| a | b | case | n | falls a | falls b | only a | only b | diverged | up both | median abs | p95 abs | "
            "median signed | max abs | fell both | fall time: median abs, p95 (ms) | distance at the fall: median abs |")
    rep.say("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    summary = []
    for a, b in pairs:
        for case in (*CASES, "all"):
            rows = np.flatnonzero(lab != "neutral") if case == "all" else np.flatnonzero(lab == case)
            if not rows.size:
                continue
            c = compare([passes[a][i] for i in rows], [passes[b][i] for i in rows])
            summary.append({"a": a, "b": b, "case": case, **c})
            rep.say(f"| {a} | {b} | {case} | {c['n']} | {c['falls_a']} | {c['falls_b']} | {c['only_a']} | {c['only_b']} | "
                    f"{c['diverged']} | {c['up_both']} | {c['median_abs_mm']:.2f} | {c['p95_abs_mm']:.2f} | "
                    f"{c['median_mm']:+.2f} | {c['max_abs_mm']:.2f} | {c['fell_both']} | "
                    f"{c['fall_time_median_ms']:.0f}, {c['fall_time_p95_ms']:.0f} | {c['fall_distance_median_mm']:.1f} |")
    rep.say()
    for name, recs in passes.items():
        r = recs[-1]
        rep.say(f"neutral gait on {name}: {r.outcome}, standing drift {r.fitness * 1000:.3f} mm"
                + (f", hand support {r.metrics['hand_support']:.4f}, energy {r.metrics['energy']:.3f} J"
                   if r.metrics else ""))
    for name, t in times.items():
        rep.say(f"wall time {name}: {t:.1f} s for {len(x)} rollouts ({len(x) / t:.2f} rollouts/s"
                f"{'' if name.startswith('cpu') else ', compilation included'})")
    rep.save(args.out)


if __name__ == "__main__":
    main()
