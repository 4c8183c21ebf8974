"""MJX's contact slots for Acroban: how many contacts the gaits touch with, and what a cap on the
slots keeps, read on the states the CPU oracle's rollouts visit (a diagnostic of the contacts, never
of a result).

Without a cap MJX reserves a slot for every candidate contact of every geom pair that may collide
(Acroban: 49, 16 for the 4 box-plane pairs, 22 for the 11 capsule-plane pairs, 7 for the
sphere-plane pairs, 4 for the box-box pair), and the solver of every world pays for every slot's
constraint rows. Its numeric ``max_contact_points`` (in the MJCF, or the oracle option
``mjx_max_contacts`` over it; this script reads every candidate against caps) keeps the deepest ``k``
candidates of each contact dimension after the narrow phase, so a cap at or above the number of
contacts that touch (distance below the margin, the only ones whose rows act) keeps the physics, and
a cap below it drops the shallowest touching contacts.

The gaits: ``--n`` per family, one Generator seeded with ``--seed``, uniform in the case's box: case 1
and case 3 at psi 2 (the families of ``mjx_solver.py``), case 4 and ``none`` at psi 4 (the widest
boxes, where gaits fall, and a fall lays links on the ground), the neutral posture, and the learned
best gaits (``best.json``) of the campaign directories ``--best`` names (a learned stance). Each runs on
the CPU oracle for ``--t-end`` s; the states it visits up to its last simulated step (a rollout that
falls stops at the end of that window, as MJX masks it) are read every ``--every`` physics steps.
On each state, MJX's own collision (``mjx.kinematics`` then ``mjx.collision``, on JAX's default
device) counts the touching contacts without a cap, then with each cap of ``--caps``: a cap *loses*
a state when it keeps fewer touching contacts there than no cap does.

With ``--check CAP``, the cap's cost and records: the same ``--check-n`` gaits (case 1 and case 3
at psi 2, as ``mjx_solver.py`` draws them) of ``--check-t-end`` s in blocks of ``--block`` run on the
device program with MJX's every candidate and with the cap (the solver at its default), each timed
after one compilation (best of ``--repeat``), their distances read against the CPU oracle's as
``mjx_solver.py`` reads a solver variant's (median and p95 difference of the gaits standing on
both, falls on one side only), beside the CPU oracle's own sensitivity.

The rule for the default, fixed before this script first ran: the smallest multiple of 4 at or above
1.5 times the largest count of touching contacts in any state read, when no cap of that size loses
a state and ``--check`` finds its records acceptable by ``mjx_solver.py``'s rule (median and p95
differences against the CPU at most 1.25 times those of every candidate, at most 2 falls more);
none (every candidate) when that is not below MJX's own count. The margin of 1.5 stands
for the states of gaits these families do not draw (a learned gait's stance, a fall's last window).

    python benchmarks/mjx_contacts.py [--n 16] [--t-end 9] [--every 5] [--caps 8 12 16 20 24]
        [--best CAMPAIGN_DIR ...] [--check CAP [--check-n 48] [--check-t-end 2] [--block 16]] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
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

FAMILIES = (("case1", 2.0), ("case3", 2.0), ("case4", 4.0), ("none", 4.0))
EVERY = 1_000_000  # mjx_max_contacts above any candidate count: MJX keeps every candidate (over the MJCF's own cap)


def _gaits(oracle: AcrobanOracle, n: int, seed: int) -> tuple[np.ndarray, list[str]]:
    """``n`` gaits of each family, then the neutral posture (the box's centre at psi 0 of case 1)."""
    rng = np.random.default_rng(seed)
    rows, names = [], []
    for case, psi in FAMILIES:
        box = MotorSpace(oracle.layout, get_case(case)).box(psi)
        rows.append(rng.uniform(box.low, box.up, size=(n, oracle.layout.dim)))
        names += [f"{case} psi {psi:g}"] * n
    neutral = MotorSpace(oracle.layout, get_case("case1")).box(0.0)
    rows.append(((neutral.low + neutral.up) / 2)[None, :])
    names.append("neutral")
    return np.vstack(rows), names


def _learned(dirs: list[str], dim: int) -> np.ndarray:
    """The parameters of every run's ``best.json`` under the campaign directories ``dirs``."""
    rows = [json.loads(p.read_text())["params"] for d in dirs for p in sorted(Path(d).glob("runs/*/best.json"))]
    return np.array(rows, dtype=float).reshape(-1, dim)


def _states(oracle: AcrobanOracle, x: np.ndarray, every: int) -> tuple[list[np.ndarray], list[bool]]:
    """Per gait, its positions every ``every`` physics steps up to its last simulated one, and
    whether it fell."""
    robot = oracle.compiled
    dt = float(robot.model.opt.timestep)
    out, fell = [], []
    for i in range(0, len(x), 8):
        records, qpos = robot.rollout(oracle.targets(x[i:i + 8]), record_qpos=True)
        assert qpos is not None
        for rec, q in zip(records, qpos):
            last = min(len(q), int(math.ceil(rec.sim_time / dt)) + 1)
            out.append(q[:last:every])
            fell.append(rec.status is not Status.OK)
    return out, fell


def touching(model, states: np.ndarray, block: int = 512) -> np.ndarray:
    """The touching contacts (distance below the included margin) of MJX's collision at each state."""
    import jax
    from mujoco import mjx

    mx = mjx.put_model(model)
    d0 = mjx.make_data(mx)

    @jax.jit
    @jax.vmap
    def count(q):
        d = mjx.collision(mx, mjx.kinematics(mx, d0.replace(qpos=q.astype(d0.qpos.dtype))))
        c = d._impl.contact
        return (c.dist < c.includemargin).sum()

    pad = -(-len(states) // block) * block
    q = np.vstack([states, np.repeat(states[:1], pad - len(states), axis=0)])
    return np.concatenate([np.asarray(count(q[a:a + block])) for a in range(0, pad, block)])[:len(states)]


def _check(rep: Report, cap: int, n: int, t_end: float, block: int, repeat: int, seed: int) -> None:
    """Time a block with and without ``cap`` and read both against the CPU oracle (module docstring)."""

    from benchmarks.mjx_solver import _against, _read, acceptable, time_and_read
    from benchmarks.mjx_solver import _gaits as _solver_gaits
    from devlearn.oracles.mjx import use_compilation_cache
    from devlearn.oracles.mjx.device import DeviceProgram
    from devlearn.oracles.mjx.targets import device_curve
    from devlearn.oracles.rollout_options import MJX_SOLVER

    use_compilation_cache()
    cpu = AcrobanOracle({"t_end": t_end, "threads": 1})
    x = _solver_gaits(cpu, n, seed)
    seeds = [np.random.SeedSequence(i) for i in range(n)]
    ref = _read(cpu.evaluate(x, seeds))
    z = np.random.default_rng(seed + 1).standard_normal(x.shape)
    own = _against(ref, _read(cpu.evaluate(x * (1 + 1e-6 * z), seeds)))
    rep.say("")
    rep.say(f"check: {n} gaits (case 1 and case 3 at psi 2) of {t_end:g} s in blocks of {block}; the CPU oracle "
            f"falls on {int(ref[1].sum())}; against itself at a 1e-06 perturbation: median {own[0]:.3f} mm, "
            f"p95 {own[1]:.3f} mm, {own[2]} falls flipped")
    rep.say("")
    rep.say("| contact slots | constraint rows (at rest) | compile (s) | device per block (s) | x every candidate's time "
            "| median vs CPU (mm) | p95 vs CPU (mm) | falls on one side | acceptable |")
    rep.say("|---|---|---|---|---|---|---|---|---|")
    pad = -(-n // block) * block
    xb = np.vstack([x, np.repeat(x[:1], pad - n, axis=0)]).reshape(-1, block, x.shape[1])
    base = None
    for option in ({"mjx_max_contacts": EVERY}, {"mjx_max_contacts": cap}):
        oracle = AcrobanOracle({"t_end": t_end, "backend": "mjx", "max_block": block, **option})
        curve = device_curve(oracle.primitive)
        assert curve is not None
        prog = DeviceProgram(oracle.compiled, solver=MJX_SOLVER)
        compile_s, best, med, p95, flips = time_and_read(prog, oracle.compiled, xb, curve, repeat, n, ref)
        if base is None:
            base = (best, med, p95, flips)
        ok = acceptable(base, med, p95, flips)
        rows = int(prog.data0._impl.efc_J.shape[0]) if hasattr(prog.data0._impl, "efc_J") else -1
        slots = option["mjx_max_contacts"]
        rep.say(f"| {'every candidate' if slots == EVERY else slots} | {rows} | {compile_s:.0f} | {best:.2f} | "
                f"{best / base[0]:.2f} | {med:.3f} | {p95:.3f} | {flips} | {'yes' if ok else 'no'} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=16, help="gaits per family")
    ap.add_argument("--t-end", type=float, default=9.0)
    ap.add_argument("--every", type=int, default=5, help="physics steps between two states read")
    ap.add_argument("--caps", type=int, nargs="+", default=[8, 12, 16, 20, 24])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--best", nargs="*", default=[], help="campaign directories whose runs' best gaits join")
    ap.add_argument("--check", type=int, help="a cap to time and read against the CPU oracle on the device program")
    ap.add_argument("--check-n", type=int, default=48)
    ap.add_argument("--check-t-end", type=float, default=2.0)
    ap.add_argument("--block", type=int, default=16, help="worlds per block of --check (16 on JAX's CPU backend)")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--out")
    args = ap.parse_args()
    rep = Report("mjx_contacts.py")

    import jax
    from mujoco.mjx._src.collision_driver import make_condim

    cpu = AcrobanOracle({"t_end": args.t_end})
    every = AcrobanOracle({"t_end": args.t_end, "backend": "mjx", "mjx_max_contacts": EVERY}).compiled.model
    x, names = _gaits(cpu, args.n, args.seed)
    learned = _learned(args.best, cpu.layout.dim)
    x = np.vstack([x, learned])
    names += ["learned best gaits"] * len(learned)
    t = time.perf_counter()
    per_gait, fell = _states(cpu, x, args.every)
    states = np.vstack(per_gait)
    family = np.repeat(np.array(names), [len(s) for s in per_gait])
    slots = len(make_condim(every))
    rep.say(f"jax {jax.__version__} on {jax.default_backend()}; {len(x)} gaits of {args.t_end:g} s "
            f"({args.n} per family, the neutral posture, {len(learned)} learned), {int(sum(fell))} fall on the CPU oracle; "
            f"{len(states):,} states read every {args.every} physics steps ({time.perf_counter() - t:.0f} s)")
    t = time.perf_counter()
    full = touching(every, states)
    rep.say(f"MJX's own slots: {slots}; touching contacts counted in {time.perf_counter() - t:.0f} s")
    rep.say("")
    rep.say("| gaits | states | touching: median | p99 | max |")
    rep.say("|---|---|---|---|---|")
    for name in dict.fromkeys(names):
        c = full[family == name]
        rep.say(f"| {name} | {len(c):,} | {np.median(c):.0f} | {np.percentile(c, 99):.0f} | {c.max()} |")
    rep.say(f"| all | {len(full):,} | {np.median(full):.0f} | {np.percentile(full, 99):.0f} | {full.max()} |")
    rep.say("")
    rep.say("| cap (mjx_max_contacts) | states where it keeps fewer touching contacts | touching contacts dropped |")
    rep.say("|---|---|---|")
    lost = {}
    for cap in sorted(args.caps):
        capped = AcrobanOracle({"t_end": args.t_end, "backend": "mjx", "mjx_max_contacts": cap}).compiled.model
        assert len(make_condim(capped)) == min(cap, slots)
        kept = touching(capped, states)
        lost[cap] = int((kept < full).sum())
        rep.say(f"| {cap} | {lost[cap]:,} of {len(full):,} | {int((full - kept).sum()):,} |")
    rule = 4 * math.ceil(1.5 * int(full.max()) / 4)
    rep.say("")
    if rule >= slots:
        rep.say(f"the rule: 1.5 x {full.max()} rounded up to a multiple of 4 is {rule}, not below MJX's {slots}: no cap")
    elif lost.get(rule, 0) == 0:
        rep.say(f"the rule: 1.5 x {full.max()} rounded up to a multiple of 4 is {rule} "
                f"({'loses no state' if rule in lost else 'not among --caps: check it with --caps'}); "
                f"constraint rows of the contacts {4 * slots} -> {4 * rule} (pyramidal, condim 3)")
    else:
        rep.say(f"the rule: {rule} loses {lost[rule]} states: no cap")
    if args.check is not None:
        _check(rep, args.check, args.check_n, args.check_t_end, args.block, args.repeat, args.seed)
    rep.save(args.out)


if __name__ == "__main__":
    main()
