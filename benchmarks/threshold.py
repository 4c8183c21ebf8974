"""The amplitude threshold: how far gaits travel against the fraction of the range a box opens.

A progress-driven clock starts only if its first box holds gaits that travel further than a robot
standing in the trolley. Trunk motion moves Acroban only above an amplitude threshold (the gait
scaled toward neutral travels little until most of its amplitude is back). This script draws the
threshold as a curve, with the clock out of the way (a fixed box), for two families of boxes:

* ``group:G`` -- release group G alone (``group:1-2``: groups 1 and 2, case 1's trunk), every
  joint of it at fraction f of its range, the other joints frozen at neutral;
* ``case:C`` -- case C's own box at the psi where its first group is open at fraction f (the
  formula of IV-A2 gives the other groups; an f below the case's psi = 0 fraction is skipped).

For each f in 0, 0.1, ..., 1: ``--n`` random gaits (uniform in the box, as the hill-climber's
initial sample) give the fall rate and the median, 90th percentile and maximum distance of the
gaits that stood; ``--cma B`` adds the best that pycma finds in the box with B rollouts, started
from the best random gait (sigma 0.3 of the box's width, population 10). The standing robot's drift
is the reference line. ``--variants`` repeats it on the modelling variants of
``early_progress.py`` and two more: ``legs-compliant`` (leg servos' position gains x0.5, trunk
kept) and ``rounded-soles`` (each sole an ellipsoid of the box's half-sizes: a foot can roll).

    python benchmarks/threshold.py --boxes group:1-2,case:case1 --n 30 --cma 120 --out benchmarks/results/threshold/base.csv
    python benchmarks/threshold.py --variants base,rounded-soles,legs-compliant --boxes group:1-2 --n 30
    python benchmarks/threshold.py --boxes group:1-2 --n 30 --cma 120 --strips benchmarks/results/threshold/strips

``--strips`` saves pycma's best gait at the ``--strip-fractions`` (JSON, for ``devlearn render
--params``) and a strip of 8 frames (PNG, ``MUJOCO_GL=egl``), with the trolley's support and the
sideways drift of its replay in the table.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import cma
import mujoco
import numpy as np
import pandas as pd

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from benchmarks._report import print_and_save_table
from benchmarks.early_progress import VARIANTS, Variant, build
from devlearn.box import Box
from devlearn.maturation import MotorSpace, get_case
from devlearn.seeding import evaluation_seeds

FRACTIONS = tuple(round(0.1 * k, 1) for k in range(11))


def _legs_compliant(spec: mujoco.MjSpec) -> None:
    for a in spec.actuators:
        if a.name[:2] in ("l_", "r_"):
            a.gainprm[0] *= 0.5
            a.biasprm[1] *= 0.5


def _rounded_soles(spec: mujoco.MjSpec) -> None:
    for g in spec.geoms:
        if g.name in ("l_foot", "r_foot"):
            g.type = mujoco.mjtGeom.mjGEOM_ELLIPSOID


ALL_VARIANTS: dict[str, Variant] = {**VARIANTS, "legs-compliant": Variant(mjcf_edit=_legs_compliant),
                                    "rounded-soles": Variant(mjcf_edit=_rounded_soles)}


def group_box(oracle, groups: set[int], f: float) -> Box:
    """Groups ``groups`` at fraction f of their ranges (towards neutral as IV-A2's scaled mode), the rest frozen."""
    t = oracle.layout.joints
    on = np.isin(t.groups.astype(int), sorted(groups))
    lo = np.where(on, t.neutral - f * (t.neutral - t.low), t.neutral)
    hi = np.where(on, t.neutral + f * (t.high - t.neutral), t.neutral)
    return oracle.layout.box(lo, hi)


def case_box(oracle, case: str, f: float) -> tuple[Box, float] | None:
    """Case ``case``'s box at the psi where its first group opens at fraction f (None: unreachable)."""
    c = get_case(case)
    if not c.gated:
        return None
    G = oracle.layout.joints.n_groups
    psi = f / math.tan(c.beta) - (c.depth(G) - 1) * math.tan(c.alpha)
    if psi < -1e-12:
        return None
    psi = max(psi, 0.0)
    return MotorSpace(oracle.layout, c).box(psi), psi


def distances(oracle, x: np.ndarray, key: int) -> tuple[np.ndarray, np.ndarray]:
    recs = oracle.evaluate(x, evaluation_seeds(7, key, len(x)))
    ok = np.array([r.status.value == "ok" for r in recs])
    return np.array([r.fitness if r.status.value == "ok" else np.nan for r in recs]), ok


def cma_best(oracle, box: Box, x0: np.ndarray, budget: int, seed: int) -> tuple[float, np.ndarray | None]:
    """The best distance pycma finds in ``box`` with ``budget`` rollouts (a fall scores nothing),
    and that gait (None when every rollout fell or there was nothing to search)."""
    free = box.free
    if budget <= 0 or not free.any():
        return math.nan, None
    lo, up = box.low[free], box.up[free]
    es = cma.CMAEvolutionStrategy(x0[free], 0.3 * float(np.mean(up - lo)),
                                  {"bounds": [lo, up], "popsize": 10, "seed": seed + 1, "verbose": -9,
                                   "CMA_stds": (up - lo) / np.mean(up - lo)})
    best, best_x, used, gen = -math.inf, None, 0, 0
    while used < budget:
        z = np.asarray(es.ask())
        x = np.tile(x0, (len(z), 1))
        x[:, free] = z
        d, ok = distances(oracle, x, 10_000 + seed * 100 + gen)
        es.tell(list(z), list(np.where(ok, -d, 1.0)))
        k = int(np.argmax(np.where(ok, d, -np.inf)))
        if ok[k] and d[k] > best:
            best, best_x = float(d[k]), x[k].copy()
        used, gen = used + len(z), gen + 1
    return (best, best_x) if math.isfinite(best) else (math.nan, None)  # every rollout fell: no distance


def strip(oracle, x: np.ndarray, out: Path) -> dict:
    """Save gait ``x`` (``out``.json, for ``devlearn render --params``) and a strip of 8 frames
    (``out``.png); return the trolley's support and the sideways drift of the replay."""
    import json

    from devlearn.render import View, render_strip

    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps({"params": x.tolist()}))
    rec = render_strip(oracle, x, out.with_suffix(".png"), 8, View(320, 360))
    return {"strip": out.with_suffix(".png").name, "hand_support": float(rec.metrics.get("hand_support", math.nan)),
            "lateral_m": float(rec.metrics.get("lateral", math.nan))}


def curve(oracle, family: str, n: int, budget: int, strips: tuple[Path, set[float]] | None = None) -> list[dict]:
    kind, _, what = family.partition(":")
    rows = []
    for k, f in enumerate(FRACTIONS):
        if kind == "group":
            a, _, b = what.partition("-")
            box, psi = group_box(oracle, set(range(int(a), int(b or a) + 1)), f), math.nan
        elif kind == "case":
            got = case_box(oracle, what, f)
            if got is None:
                continue
            box, psi = got
        else:
            raise SystemExit(f"threshold.py: --boxes {family!r}: expected group:G, group:G1-G2 or case:NAME")
        x = box.uniform(np.random.default_rng(1000 + k), n)
        d, ok = distances(oracle, x, k)
        stood = d[ok]
        best_random = x[int(np.nanargmax(np.where(ok, d, -np.inf)))] if ok.any() else box.neutral
        found, found_x = cma_best(oracle, box, best_random, budget, k)
        rows.append({"box": family, "fraction": f, "psi": psi, "n": n, "falls": float(1 - ok.mean()),
                     "median_cm": 100 * float(np.median(stood)) if ok.any() else math.nan,
                     "p90_cm": 100 * float(np.percentile(stood, 90)) if ok.any() else math.nan,
                     "max_cm": 100 * float(stood.max()) if ok.any() else math.nan,
                     "cma_budget": budget, "cma_best_cm": 100 * found})
        if strips is not None and f in strips[1] and found_x is not None:
            rows[-1].update(strip(oracle, found_x, strips[0] / f"{family.replace(':', '_')}_f{round(100 * f):03d}"))
        r = rows[-1]
        print(f"  {family} f={f:.1f}: falls {r['falls']:.0%}, median {r['median_cm']:.2f}, p90 {r['p90_cm']:.2f}, "
              f"max {r['max_cm']:.2f}, cma {r['cma_best_cm']:.2f} cm", file=sys.stderr, flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--boxes", default="group:1-2,group:1,group:2,case:case1,case:case3,case:case4")
    ap.add_argument("--variants", default="base", help=f"comma-separated, of {', '.join(ALL_VARIANTS)}")
    ap.add_argument("--n", type=int, default=30, help="random gaits per fraction")
    ap.add_argument("--cma", type=int, default=0, help="pycma rollouts per fraction (0: none)")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--out", type=Path, help="CSV of every row")
    ap.add_argument("--strips", type=Path, help="save pycma's best gait (JSON) and a strip of frames (PNG) here")
    ap.add_argument("--strip-fractions", default="0.5,1.0", help="the fractions to draw (default: 0.5,1.0)")
    args = ap.parse_args()
    unknown = [v for v in args.variants.split(",") if v not in ALL_VARIANTS]
    if unknown:
        raise SystemExit(f"threshold.py: unknown variants {unknown}; accepted: {', '.join(ALL_VARIANTS)}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.variants.split(","):
            oracle = build(ALL_VARIANTS[name], Path(tmp), name, args.threads)
            stand = oracle.evaluate(oracle.layout.neutral()[None], evaluation_seeds(0, 0, 1))[0]
            print(f"== {name}: standing drift {100 * stand.fitness:.2f} cm", file=sys.stderr, flush=True)
            for family in args.boxes.split(","):
                draw = None if args.strips is None else (
                    args.strips / name, {float(v) for v in args.strip_fractions.split(",")})
                rows += [{"variant": name, "standing_cm": 100 * stand.fitness, **r}
                         for r in curve(oracle, family, args.n, args.cma, draw)]
    print_and_save_table(pd.DataFrame(rows), args.out)


if __name__ == "__main__":
    main()
