"""Does proximo-distal freezing and freeing (PDFF) emerge on the reaching arm without a schedule?

Stulp & Oudeyer (ICDL 2012; Developmental Science 2017) found that a covariance-adapting optimizer
reaching with a planar arm first explores mostly with the shoulder and frees the distal joints
later: each joint's exploration peaks later the further it is from the shoulder. This script runs
the ``arm`` oracle under the ungated case ``none`` with the fixed clock (no maturational schedule),
for each arm and optimizer over ``--seeds`` seeds (and, with ``--targets``, over several targets,
one run per seed and target), and records after every update each joint's share of the search
distribution's variance (:meth:`Optimizer.exploration_per_joint`, width-normalised, summing to 1).

Two statistics of the same runs:

* **The page's, per run.** ``peak_update[j]``: the update at which joint j's share, smoothed by a
  centred moving average of ``--smooth`` updates, is largest; ``rho``: Spearman's rho between the
  joint's rank from the shoulder (1..J) and its peak update (rho > 0: the distal joints peak later).
  Per cell: the median rho over runs with a bootstrap 95 % CI of the median, the share of runs with
  rho > 0 and the one-sided Wilcoxon signed-rank p of median rho > 0.
* **The papers', per cell.** Per joint and update, the largest eigenvalue of the joint's covariance,
  averaged over every run of the cell, normalised to sum 1 over the joints at each update, and the
  update at which each joint's normalised curve is largest (``plotlearninghistorymaturation.m`` at
  bb8357c, lines 47, 53, 107 and 109: ``max(eig(covar))``, ``mean`` over the histories, divided by
  the sum, ``max``). ``papers_rho`` is Spearman's rho of those peaks (``papers_spread``: the curve's largest departure
  from 1/J, below which its peaks order noise); ``papers_rho_seed`` the same
  statistic per seed (its targets' runs averaged), with its median and CI over the seeds. The
  optimizers report the covariance's diagonal (:meth:`exploration_variances`), so the largest
  eigenvalue is the largest variance of the joint's parameters: exact for PI-BB and separable
  CMA-ES (diagonal), the largest diagonal entry for full CMA-ES.

**Ties.** A peak is the update of a curve's largest value; where another update's value lies within
a relative ``--tie-rtol`` (1e-9) of it, the peak is a tie: the joint's peak is reported as -1 and
the run's (or cell's) rho as NaN, counted in ``ties``, not read off an index that round-off picks.
``min_gap`` is, per run, the smallest relative gap between a joint's peak and its runner-up over
the joints: a rho whose ``min_gap`` is far above the round-off of a run (about 1e-12 after 100
updates here) does not depend on the machine's last bits; one near it may.

``rho_magnitude`` is the page's statistic on each joint's width-normalised variance itself;
``rho_end_effector`` on each joint's share of the end effector's variance at the reach, linearised
at the distribution's mean (:meth:`ArmOracle.end_effector_variance`). ``spread``: the largest
departure of a smoothed share from 1/J (below about 0.01 the shares never leave uniform).

Arms (``--arms``, comma-separated): ``human`` (the ICDL 2012 code's link ratio 0.6), ``uniform``,
``reversed`` (10 joints, ``models/arm/joints.toml``); ``human6``, ``uniform6``, ``inverted6`` (the
2017 code's six links, ``getlinklengths.m`` at bb8357c, lines 46-72); ``lengths`` with
``--lengths 1.5,1.25,...`` (any joint count); ``--joints FILE`` a joint table of its own.

Profiles (``--profile``):

* ``today`` (default): the page's earlier set-up: the 10-joint arms, one target (``--target``), the
  cost without the limit term, PI-BB's width rule (floor ``min(0.01, sigma0)``, cap 1/3 of the
  width), no mean sample;
* ``2017``: the published code's (``dmp_bbo_matlab`` at bb8357c): the three 6-link arms, the 20
  targets of ``main_maturation.m`` (lines 43-56), one run each (``maturationoptimization.m``, lines
  61-67: an optimisation per target, the curves averaged over all of them), the limit term
  (``task_maturation.m``, lines 74-77 and 98), the initial covariance 0.05 I (line 45 of
  ``maturationoptimization.m``), the bounds [0.05 0.05 10] per joint (line 53) and the mean as
  first sample (``evolutionaryoptimization.m``, line 64). CMA-ES starts from the same variance,
  with the floor and cap on each parameter's deviation (``min_std``, ``max_std``) and the mean
  first; the relative floor has no pycma counterpart (:mod:`devlearn.optimizers.cma_es`).

``--limit-weight``, ``--covar-bounds REL,FLOOR,CAP`` (``inf``: no cap; ``none``: PI-BB's width
rule) and ``--first-is-mean 0/1`` override a profile's choice, one at a time, for the ablations.

    python benchmarks/arm_pdff.py --seeds 20 --sigma0 0.0024 --out benchmarks/results/arm_pdff/small_start
    python benchmarks/arm_pdff.py --profile 2017 --seeds 20 --jobs 2 --out benchmarks/results/arm_pdff/p2017
"""

from __future__ import annotations

import argparse
import functools
import io
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats as sps

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from benchmarks._report import Report, print_and_save_table
from devlearn.loop import DevelopmentalLoop
from devlearn.oracles.arm import ARMS_2017, target_grid
from devlearn.registry import oracles
from devlearn.report.figures import palette_png
from devlearn.run import RunConfig, build

MORPHOLOGIES = ("human", "uniform", "reversed")
ARMS: dict[str, dict[str, Any]] = {
    **{m: {"morphology": m} for m in MORPHOLOGIES},
    **{name: {"n_joints": len(lengths), "link_lengths": list(lengths)} for name, lengths in ARMS_2017.items()},
}
PROFILES: dict[str, dict[str, Any]] = {
    "today": {"arms": ",".join(MORPHOLOGIES), "targets": None, "limit_weight": 0.0, "covar_bounds": None,
              "first_is_mean": False},
    "2017": {"arms": ",".join(ARMS_2017), "targets": "grid20", "limit_weight": 1.0, "covar_bounds": (0.05, 0.05, 10.0),
             "first_is_mean": True},
}
VAR_2017 = 0.05  # maturationoptimization.m at bb8357c, line 45: covar_init = 0.05 * eye
BLOCK_2017 = 5  # task_maturation_solver.m, line 35: 5 basis functions, one distribution per joint
MJCF_OPTIONS = {"joints": "models/arm/joints.toml", "t_end": "0.6", "ramp_time": "0"}  # the kinematic arm's horizon
TIE_RTOL = 1e-9


def optimizer_options(name: str, batch: int, sigma0: float | None = None, *, width: float | None = None,
                      covar_bounds: tuple[float, float, float] | None = None, first_is_mean: bool = False,
                      code_start: bool = False) -> dict:
    """The 2017 study's PI-BB update (batch, eliteness 10, covariance learning rate 1); CMA-ES with
    the same population; ``sigma0`` (a fraction of the box width) when given. ``code_start``: the
    2017 code's initial variance 0.05 (in the parameters' units: ``width`` is the box's, the same
    for every parameter of the arm); ``covar_bounds``: the code's bounds, PI-BB's per joint and, for
    CMA-ES, the floor and cap on each parameter's deviation (relative floor: none in pycma)."""
    start = {} if sigma0 is None else {"sigma0": sigma0}
    mean_first = {"first_is_mean": True} if first_is_mean else {}
    if name == "pi2":
        base = {"batch_size": batch, "eliteness": 10.0, "learning_rate": 1.0}
        if code_start:
            base.update(covar_init=VAR_2017, covar_block=BLOCK_2017)
        if covar_bounds is not None:
            return {**base, **start, "covar_bounds": tuple(covar_bounds), "covar_block": BLOCK_2017, **mean_first}
        if code_start:  # the code's start under the width rule: the floor at the start, as small_start
            assert width is not None
            start = {"sigma0": math.sqrt(VAR_2017) / width}
        floor = {} if "sigma0" not in start else {"min_std": min(0.01, start["sigma0"])}
        return {**base, **start, **floor, **mean_first}
    if name in ("cma", "cma-sep"):
        opts: dict[str, Any] = {"popsize": batch, "diagonal": name == "cma-sep", **start, **mean_first}
        if code_start:
            assert width is not None
            opts["sigma0"] = math.sqrt(VAR_2017) / width
        if covar_bounds is not None:
            assert width is not None
            _, floor_var, cap_var = covar_bounds
            opts["min_std"] = math.sqrt(floor_var) / width
            if math.isfinite(cap_var):
                opts["max_std"] = math.sqrt(cap_var) / width
        return opts
    return start


OPTIMIZERS = {"cma": "cma", "cma-sep": "cma", "pi2": "pi2"}  # the benchmark's label -> the registry's name


def arm_options(arm: str, args) -> dict[str, Any]:
    """The oracle options of a named arm (module docstring) under ``args``."""
    if arm == "lengths":
        if not args.lengths:
            raise SystemExit("arm 'lengths' needs --lengths L1,L2,...")
        lengths = [float(v) for v in args.lengths.split(",")]
        base: dict[str, Any] = {"n_joints": len(lengths), "link_lengths": lengths}
    elif arm in ARMS:
        base = dict(ARMS[arm])
    else:
        raise SystemExit(f"unknown arm {arm!r}: one of {sorted(ARMS) + ['lengths']}")
    if args.joints:
        base["joints"] = args.joints
        if arm in MORPHOLOGIES:
            base.pop("n_joints", None)
    if args.limit_weight:
        base["limit_weight"] = args.limit_weight
    return base


@functools.cache
def parameter_width(oracle: str, options_json: str) -> float:
    """The width of the first parameter's range in the whole motor space (every parameter's, on
    an arm whose joints share their range): what turns the code's absolute variances into the
    width fractions of devlearn's CMA-ES."""
    o = oracles.get(oracle)(json.loads(options_json))
    return float(o.layout.box(o.layout.joints.low, o.layout.joints.high).width[0])


def one_run(arm: str, optimizer: str, seed: int, target: tuple[float, float], args) -> dict[str, np.ndarray]:
    """One run's curves after each update: ``shares`` (U+1, J), ``magnitudes`` (width-normalised
    variance per joint), ``largest`` (the largest variance of each joint's parameters, in their own
    units: the papers' measure), ``hand`` (end-effector variance per joint) and ``best`` (U+1,)."""
    oracle_options: dict[str, Any] = {**arm_options(arm, args), "joint_limits": args.joint_limits,
                                      "target": list(target)}
    if args.primitive:
        oracle_options["primitive"] = args.primitive
    if args.oracle == "mjcf":  # the dynamic twin: the human-like arm, the table's DMP and its reach task
        oracle_options = {**MJCF_OPTIONS, **dict(kv.split("=", 1) for kv in args.oracle_opt)}
    width = parameter_width(args.oracle, json.dumps(oracle_options, sort_keys=True))
    options = optimizer_options(optimizer, args.batch, args.sigma0, width=width, covar_bounds=args.covar_bounds,
                                first_is_mean=args.first_is_mean, code_start=args.profile == "2017")
    config = RunConfig(oracle=args.oracle, optimizer=OPTIMIZERS[optimizer], schedule="fixed", case="none",
                       iterations=args.updates, seed=seed, oracle_options=oracle_options, optimizer_options=options)
    c = build(config)
    loop = DevelopmentalLoop(c.oracle, c.optimizer, c.schedule, c.motor_space, c.budget, seed,
                             loss_policy=c.loss_policy, goal=c.goal, curriculum=c.curriculum)
    layout = c.oracle.layout
    full = layout.box(layout.joints.low, layout.joints.high)
    joint = layout.joint_of_parameter()
    shares, magnitudes, largest, best, hand = [], [], [], [], []
    for _ in loop.iterate():
        s = c.optimizer.exploration_per_joint(layout)
        var = c.optimizer.exploration_variances()
        mean = c.optimizer.search_mean()
        assert s is not None and var is not None and mean is not None
        if hasattr(c.oracle, "end_effector_variance"):  # the kinematic arm's diagnostic
            hand.append(c.oracle.end_effector_variance(mean, var))
        else:
            hand.append(np.full(layout.n_joints, np.nan))
        shares.append(s)
        magnitudes.append(np.bincount(joint, var / full.width**2, minlength=layout.n_joints))
        top = np.zeros(layout.n_joints)
        np.maximum.at(top, joint, var)
        largest.append(top)
        best.append(-loop.state.best_fitness)
    return {"shares": np.array(shares), "magnitudes": np.array(magnitudes), "largest": np.array(largest),
            "best": np.array(best), "hand": np.array(hand)}


def smooth(shares: np.ndarray, width: int) -> np.ndarray:
    """A centred moving average over updates (the window shrinks at the ends), per joint."""
    if width <= 1:
        return shares
    c = np.cumsum(np.vstack([np.zeros(shares.shape[1]), shares]), axis=0)
    T, h = len(shares), width // 2
    lo, hi = np.clip(np.arange(T) - h, 0, T), np.clip(np.arange(T) + h + 1, 0, T)
    return (c[hi] - c[lo]) / (hi - lo)[:, None]


def peaks(curves: np.ndarray, rtol: float | None = None) -> tuple[np.ndarray, float]:
    """Each joint's peak update (0-based; -1 where the peak is a tie: another update within a
    relative ``rtol`` of the largest value) of ``curves`` (U, J), and the smallest relative gap
    between a joint's largest value and its runner-up (inf with one update)."""
    rtol = TIE_RTOL if rtol is None else rtol
    c = np.asarray(curves, dtype=float)
    top = np.max(c, axis=0)
    near = c >= top - rtol * np.abs(top)
    peak = np.where(near.sum(axis=0) > 1, -1, np.argmax(c, axis=0))
    if len(c) < 2:
        return peak, math.inf
    second = np.sort(c, axis=0)[-2]
    gap = (top - second) / np.where(top != 0, np.abs(top), 1.0)
    return peak, float(np.min(gap))


def rho_of_peaks(peak: np.ndarray) -> float:
    """Spearman's rho of (rank from the shoulder, peak update); NaN when a peak is a tie (-1) or every
    peak falls on one update."""
    if np.any(peak < 0) or np.all(peak == peak[0]):
        return math.nan
    return float(sps.spearmanr(np.arange(1, len(peak) + 1), peak).statistic)


def run_statistics(shares: np.ndarray, width: int) -> tuple[np.ndarray, float, float]:
    """The peak update of each joint (0-based, -1: a tie), Spearman's rho of (rank from the shoulder,
    peak update) and the largest departure of a smoothed share from 1/J."""
    s = smooth(shares, width)
    peak, _ = peaks(s)
    spread = float(np.abs(s - 1.0 / s.shape[1]).max())
    return peak, rho_of_peaks(peak), spread


def papers_curve(largest: np.ndarray) -> np.ndarray:
    """(U, J) the papers' curve of runs' ``largest`` (R, U, J): the mean over runs, normalised to sum
    1 over the joints at each update (``plotlearninghistorymaturation.m``, lines 53 and 107)."""
    mean = np.mean(largest, axis=0)
    return mean / mean.sum(axis=1, keepdims=True)


def bootstrap_median_ci(values: np.ndarray, rng: np.random.Generator, n: int = 10_000) -> tuple[float, float]:
    v = values[np.isfinite(values)]
    if len(v) < 2:
        return math.nan, math.nan
    meds = np.median(rng.choice(v, (n, len(v)), replace=True), axis=1)
    return float(np.quantile(meds, 0.025)), float(np.quantile(meds, 0.975))


def as_shares(values: np.ndarray) -> np.ndarray:
    """Each row divided by its sum (NaN where it sums to 0)."""
    total = values.sum(axis=-1, keepdims=True)
    return np.where(total > 0, values / np.where(total > 0, total, 1.0), np.nan)


def _axes(curves: dict, magnitude: bool):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    opts = list(dict.fromkeys(o for _, o in curves))
    arms = list(dict.fromkeys(a for a, _ in curves))
    from matplotlib.ticker import MaxNLocator

    fig, axes = plt.subplots(len(opts), len(arms), figsize=(5.4 * len(arms), 4.2 * len(opts)), dpi=100,
                             squeeze=False, sharey=not magnitude)
    for ax in axes.flat:  # the x axis counts updates: integer ticks only
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    return plt, fig, axes, opts, arms


def _save(plt, fig, path: Path) -> None:
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    path.write_bytes(palette_png(buf.getvalue()))  # a third of the bytes: the study stays within its 5 MB


def figure(curves: dict, path: Path, updates: int, width: int, magnitude: bool = False,
           ylabel: str | None = None) -> None:
    """One panel per optimizer and arm: each joint's median curve, shoulder dark, hand light;
    shares on a linear axis, magnitudes (width-normalised variances) on a log axis."""
    plt, fig, axes, opts, arms = _axes(curves, magnitude)
    for r, opt in enumerate(opts):
        for k, arm in enumerate(arms):
            ax = axes[r][k]
            if (arm, opt) not in curves:
                ax.set_visible(False)
                continue
            med = smooth(np.median(curves[(arm, opt)], axis=0), width)  # (U+1, J) median over runs
            J = med.shape[1]
            colours = plt.cm.viridis(np.linspace(0, 0.95, J))
            for j in range(J):
                ax.plot(np.arange(1, len(med) + 1), med[:, j], color=colours[j],
                        label="shoulder" if j == 0 else ("hand" if j == J - 1 else None))
            if magnitude:
                ax.set_yscale("log")
            else:
                ax.axhline(1.0 / J, color="grey", lw=0.8, ls=":")
            ax.set_title(f"{opt}, {arm} arm")
            ax.set_xlim(1, updates + 1)
            ax.set_xlabel("update")
            if k == 0:
                what = ylabel or ("variance / width² per joint" if magnitude else "share of exploration")
                ax.set_ylabel(f"{what} (median, {width}-update mean)")
            ax.legend(loc="upper right", fontsize=8)
    _save(plt, fig, path)


def papers_figure(largest: dict, path: Path, updates: int) -> None:
    """The papers' curve per optimizer and arm: each joint's normalised mean largest eigenvalue,
    with its peak marked (a tie unmarked)."""
    plt, fig, axes, opts, arms = _axes(largest, False)
    for r, opt in enumerate(opts):
        for k, arm in enumerate(arms):
            ax = axes[r][k]
            if (arm, opt) not in largest:
                ax.set_visible(False)
                continue
            curve = papers_curve(largest[(arm, opt)])
            peak, _ = peaks(curve)
            J = curve.shape[1]
            colours = plt.cm.viridis(np.linspace(0, 0.95, J))
            x = np.arange(1, len(curve) + 1)
            for j in range(J):
                ax.plot(x, curve[:, j], color=colours[j], label=f"joint {j + 1}")
                if peak[j] >= 0:
                    ax.plot(x[peak[j]], curve[peak[j], j], "o", color=colours[j], mec="k")
                    ax.annotate(str(j + 1), (x[peak[j]], curve[peak[j], j]), fontsize=7, ha="center", va="bottom")
            ax.axhline(1.0 / J, color="grey", lw=0.8, ls=":")
            ax.set_title(f"{opt}, {arm} arm (peaks: {', '.join(str(p + 1) if p >= 0 else 'tie' for p in peak)})",
                         fontsize=9)
            ax.set_xlim(1, updates + 1)
            ax.set_xlabel("update")
            if k == 0:
                ax.set_ylabel("largest eigenvalue per joint, mean over runs, normalised")
            ax.legend(loc="upper right", fontsize=7)
    _save(plt, fig, path)


def parse_bounds(text: str | None) -> tuple[float, float, float] | None:
    if text is None or text.lower() == "none":
        return None
    values = tuple(float(v) for v in text.split(","))
    if len(values) != 3:
        raise SystemExit(f"--covar-bounds needs REL,FLOOR,CAP, got {text!r}")
    return values  # type: ignore[return-value]


def parse_targets(text: str | None, target: tuple[float, float]) -> list[tuple[float, float]]:
    if text is None:
        return [tuple(target)]  # type: ignore[list-item]
    if text == "grid20":
        return [(float(x), float(y)) for x, y in target_grid()]
    return [tuple(float(v) for v in p.split(",")) for p in text.split(";")]  # type: ignore[misc]


def _task(task: tuple) -> tuple[tuple, dict[str, np.ndarray], float]:
    arm, opt, seed, k, target, args = task
    t = time.perf_counter()
    out = one_run(arm, opt, seed, target, args)
    return (arm, opt, seed, k), out, time.perf_counter() - t


def main(argv=None) -> None:
    global TIE_RTOL
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="today", choices=sorted(PROFILES))
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--updates", type=int, default=100)
    ap.add_argument("--batch", type=int, default=20)
    ap.add_argument("--optimizers", default="cma,cma-sep,pi2", help=f"labels among {sorted(OPTIMIZERS)}")
    ap.add_argument("--sigma0", type=float, default=None,
                    help="initial standard deviation as a fraction of the box width (default: each optimizer's)")
    ap.add_argument("--smooth", type=int, default=9, help="moving-average window (updates) before the peaks")
    ap.add_argument("--arms", "--morphologies", dest="arms", default=None,
                    help=f"among {sorted(ARMS) + ['lengths']} (default: the profile's)")
    ap.add_argument("--lengths", default=None, help="the 'lengths' arm's link lengths, e.g. 1.5,1.25,0.4,0.15,0.15,0.1")
    ap.add_argument("--joints", default=None, help="a joint table (TOML) for every arm")
    ap.add_argument("--primitive", default="accel-rbf", help="the arm's primitive ('' for the joint table's DMP)")
    ap.add_argument("--joint-limits", default="ignore", choices=["ignore", "fail"])
    ap.add_argument("--target", type=float, nargs=2, default=(0.5, 0.5))
    ap.add_argument("--targets", default="profile", help="'grid20', 'x,y;x,y;...', or 'one' (--target)")
    ap.add_argument("--limit-weight", type=float, default=None, help="the limit term's weight (default: the profile's)")
    ap.add_argument("--covar-bounds", default="profile", help="REL,FLOOR,CAP (inf: no cap) or none")
    ap.add_argument("--first-is-mean", type=int, choices=[0, 1], default=None)
    ap.add_argument("--tie-rtol", type=float, default=1e-9, help="peaks within this relative gap tie")
    ap.add_argument("--jobs", type=int, default=1, help="runs at once (processes)")
    ap.add_argument("--oracle", default="arm", choices=["arm", "mjcf"],
                    help="arm: kinematics; mjcf: the MuJoCo twin (human morphology, the table's DMP, --oracle-opt)")
    ap.add_argument("--oracle-opt", action="append", default=[], metavar="KEY=VALUE",
                    help="an mjcf option over joints=models/arm/joints.toml t_end=0.6 ramp_time=0")
    ap.add_argument("--out", default=None, help="a folder for runs.csv, cells.csv, curves.npz, pdff.png, report.txt")
    args = ap.parse_args(argv)
    prof = PROFILES[args.profile]
    args.arms = args.arms or prof["arms"]
    args.limit_weight = prof["limit_weight"] if args.limit_weight is None else args.limit_weight
    args.covar_bounds = prof["covar_bounds"] if args.covar_bounds == "profile" else parse_bounds(args.covar_bounds)
    args.first_is_mean = prof["first_is_mean"] if args.first_is_mean is None else bool(args.first_is_mean)
    targets_text = prof["targets"] if args.targets == "profile" else (None if args.targets == "one" else args.targets)
    targets = parse_targets(targets_text, args.target)
    TIE_RTOL = args.tie_rtol
    report = Report("arm_pdff.py")
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    cells_order = [(arm, opt) for opt in args.optimizers.split(",") for arm in args.arms.split(",")]
    tasks = [(arm, opt, seed, k, target, args) for arm, opt in cells_order for seed in range(args.seeds)
             for k, target in enumerate(targets)]
    results: dict[tuple, dict[str, np.ndarray]] = {}
    cpu: dict[tuple, float] = {}
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as pool:
            for key, out, dt in pool.map(_task, tasks, chunksize=4):
                results[key], cpu[key] = out, dt
    else:
        for task in tasks:
            key, out, dt = _task(task)
            results[key], cpu[key] = out, dt
    rows, cells, curves, mags, hands, largest = [], [], {}, {}, {}, {}
    for arm, opt in cells_order:
        keys = [(arm, opt, seed, k) for seed in range(args.seeds) for k in range(len(targets))]
        runs = [results[key] for key in keys]
        cell_rows = []
        for (_, _, seed, k), r in zip(keys, runs):
            peak, rho, spread = run_statistics(r["shares"], args.smooth)
            _, gap = peaks(smooth(r["shares"], args.smooth))
            rho_abs = rho_of_peaks(run_statistics(r["magnitudes"], args.smooth)[0])
            rho_hand = rho_of_peaks(peaks(smooth(as_shares(r["hand"]), args.smooth))[0])
            cell_rows.append({"optimizer": opt, "arm": arm, "seed": seed, "target_x": targets[k][0],
                              "target_y": targets[k][1], "rho": rho, "rho_magnitude": rho_abs,
                              "rho_end_effector": rho_hand, "spread": spread, "tie": bool(np.any(peak < 0)),
                              "min_gap": gap, "final_best_cost": r["best"][-1],
                              **{f"peak_j{j + 1}": int(p) + 1 if p >= 0 else -1 for j, p in enumerate(peak)}})
        rows.extend(cell_rows)
        frame = pd.DataFrame(cell_rows)
        curves[(arm, opt)] = np.array([r["shares"] for r in runs])
        mags[(arm, opt)] = np.array([r["magnitudes"] for r in runs])
        hands[(arm, opt)] = np.array([as_shares(r["hand"]) for r in runs])
        largest[(arm, opt)] = np.array([r["largest"] for r in runs])
        r_ = frame["rho"].to_numpy(dtype=float)
        lo, hi = bootstrap_median_ci(r_, rng)
        finite = r_[np.isfinite(r_)]
        p = float(sps.wilcoxon(finite, alternative="greater").pvalue) if len(finite) >= 5 and np.any(finite) else math.nan
        pcurve = papers_curve(largest[(arm, opt)])
        ppeak, pgap = peaks(pcurve)
        per_seed = np.array([rho_of_peaks(peaks(papers_curve(largest[(arm, opt)][
            [i for i, key in enumerate(keys) if key[2] == seed]]))[0]) for seed in range(args.seeds)])
        slo, shi = bootstrap_median_ci(per_seed, rng)
        peaks_cols = frame[[c for c in frame.columns if c.startswith("peak_j")]].replace(-1, np.nan)
        cells.append({"optimizer": opt, "arm": arm, "runs": len(frame), "median_rho": float(np.nanmedian(r_)),
                      "ci_low": lo, "ci_high": hi, "share_rho_pos": float(np.mean(finite > 0)), "wilcoxon_p": p,
                      "ties": int(frame["tie"].sum()),
                      "runs_gap_below_1e-6": int((frame["min_gap"] < 1e-6).sum()),
                      "median_rho_magnitude": float(np.nanmedian(frame["rho_magnitude"])),
                      "median_rho_end_effector": float(np.nanmedian(frame["rho_end_effector"])),
                      "spread": float(frame["spread"].median()),
                      "median_peak_shoulder": float(np.nanmedian(peaks_cols.iloc[:, 0])),
                      "median_peak_hand": float(np.nanmedian(peaks_cols.iloc[:, -1])),
                      "papers_rho": rho_of_peaks(ppeak),
                      "papers_peaks": " ".join(str(v + 1) if v >= 0 else "tie" for v in ppeak),
                      "papers_gap": pgap,
                      "papers_spread": float(np.abs(pcurve - 1.0 / pcurve.shape[1]).max()),
                      "papers_rho_seed_median": float(np.nanmedian(per_seed)) if np.isfinite(per_seed).any() else math.nan,
                      "papers_rho_seed_low": slo, "papers_rho_seed_high": shi,
                      "median_final_cost": float(frame["final_best_cost"].median()),
                      "cpu_s": float(sum(cpu[key] for key in keys))})
        c_ = cells[-1]
        report.say(f"{opt:7s} {arm:9s} runs {c_['runs']} median rho {c_['median_rho']:+.2f} [{lo:+.2f}, {hi:+.2f}] "
                   f"rho>0 {c_['share_rho_pos']:.0%} p {p:.2g} ties {c_['ties']} | papers: rho {c_['papers_rho']:+.2f} "
                   f"peaks {c_['papers_peaks']} per seed {c_['papers_rho_seed_median']:+.2f} [{slo:+.2f}, {shi:+.2f}] "
                   f"| rho_mag {c_['median_rho_magnitude']:+.2f} rho_hand {c_['median_rho_end_effector']:+.2f} "
                   f"spread {c_['spread']:.3f} final cost {c_['median_final_cost']:.3g} ({c_['cpu_s']:.0f} s cpu)")
    table = pd.DataFrame(cells)
    out = Path(args.out) if args.out else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        pd.DataFrame(rows).to_csv(out / "runs.csv", index=False, float_format="%.6g")
        arrays: dict[str, Any] = {f"{o}_{m}": v for (m, o), v in curves.items()}
        arrays.update({f"magnitude_{o}_{m}": v for (m, o), v in mags.items()})
        arrays.update({f"end_effector_{o}_{m}": v for (m, o), v in hands.items()})
        arrays.update({f"largest_{o}_{m}": v for (m, o), v in largest.items()})
        np.savez_compressed(out / "curves.npz", **arrays)
        figure(curves, out / "pdff.png", args.updates, args.smooth)
        figure(mags, out / "pdff_magnitude.png", args.updates, args.smooth, magnitude=True)
        figure(hands, out / "pdff_end_effector.png", args.updates, args.smooth,
               ylabel="share of the hand's variance")
        papers_figure(largest, out / "pdff_papers.png", args.updates)
        settings = {k: v for k, v in vars(args).items()}
        settings["targets"] = [list(t) for t in targets]
        (out / "settings.json").write_text(json.dumps(settings, indent=1) + "\n")
    print_and_save_table(table, out / "cells.csv" if out is not None else None)
    report.say(f"wall {time.perf_counter() - t0:.0f} s")
    report.save(str(out / "report.txt") if out is not None else None)


if __name__ == "__main__":
    main()
