"""How close the acroban oracle runs to bare MuJoCo stepping of the same model (issue 3, item 6).

In one process, on the same 30 candidates (random gaits of case1 at psi=0: none falls, so every
rollout is a full ``t_end``) and with the same thread count:

(a) bare MuJoCo: ``mujoco.rollout.Rollout(nthread=T)`` stepping the oracle's own compiled model
    (its sensors included) through the 30 precomputed servo target sequences, the trolley's wheel
    command held at Vtarget, sensors recorded -- no fall checks, no trolley feedback, no metrics --
    for as many steps as the oracle simulates (t_end plus its 0.5 s settle time);
(b) the ``acroban`` oracle: ``evaluate`` on the same candidates (CPG targets, trolley feedback,
    fall and divergence checks, metrics).

Then the oracle with 1 thread against T threads, and the cost of falling rollouts (gaits of case2,
which fall early) against the full ones. Absolute times are noisy on a shared machine; the ratios
are measured in the same run. The last line is ``ratio=<b/a>`` (target <= 1.10).

    python benchmarks/rollout_speed.py [--threads 2] [--n 30] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np
from mujoco import rollout as mjrollout

from devlearn import registry
from devlearn.maturation import MotorSpace, get_case
from devlearn.seeding import evaluation_seeds


def best_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--n", type=int, default=30)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=9.0)
    args = ap.parse_args()

    oracle = registry.oracles.get("acroban")({"threads": args.threads, "t_end": args.t_end})
    plan = oracle.compiled
    m = oracle.model
    x = MotorSpace(oracle.layout, get_case("case1")).box(0.0).uniform(np.random.default_rng(0), args.n)
    seeds = evaluation_seeds(0, 0, args.n)

    # (a) bare stepping of the same model and controls
    ctrl = np.zeros((args.n, plan.n_steps, m.nu))
    ctrl[:, :, plan.servo_actuators] = oracle.targets(x)
    ctrl[:, :, plan.trolley.actuator] = oracle.options.trolley_speed
    data = [mujoco.MjData(m) for _ in range(args.threads)]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    d0 = mujoco.MjData(m)
    mujoco.mj_forward(m, d0)
    state0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d0, state0, spec)
    warm = np.zeros((args.n, m.nv))
    one = registry.oracles.get("acroban")({"threads": 1, "t_end": args.t_end})
    recs = oracle.evaluate(x, seeds)
    n_fell = sum(r.status.value != "ok" for r in recs)
    one.evaluate(x[:1], seeds[:1])  # compile before timing
    # interleaved, best of --repeat: the machine's load changes between runs, not within one pair
    xf = MotorSpace(oracle.layout, get_case("case2")).box(0.0).uniform(np.random.default_rng(1), args.n)
    rf = oracle.evaluate(xf, seeds)
    t_a = t_b = t_1 = t_f = t_a1 = float("inf")
    c_a = c_b = float("inf")  # CPU time of all threads: insensitive to other processes' load
    with mjrollout.Rollout(nthread=args.threads) as pool, mjrollout.Rollout(nthread=1) as pool1:
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            pool1.rollout(m, data[:1], state0[None, :], ctrl, initial_warmstart=warm)
            t_a1 = min(t_a1, time.perf_counter() - t0)
            t0, c0 = time.perf_counter(), time.process_time()
            pool.rollout(m, data, state0[None, :], ctrl, initial_warmstart=warm)
            t_a, c_a = min(t_a, time.perf_counter() - t0), min(c_a, time.process_time() - c0)
            t0, c0 = time.perf_counter(), time.process_time()
            oracle.evaluate(x, seeds)
            t_b, c_b = min(t_b, time.perf_counter() - t0), min(c_b, time.process_time() - c0)
            t_1 = min(t_1, best_time(lambda: one.evaluate(x, seeds), 1))
            t_f = min(t_f, best_time(lambda: oracle.evaluate(xf, seeds), 1))

    steps = args.n * plan.n_steps
    print(f"model nv={m.nv} dt={m.opt.timestep} {args.n} candidates x {args.t_end} s (+{oracle.options.settle_time} s settle) "
          f"({n_fell} fell), {args.threads} threads, best of {args.repeat}")
    print(f"(a) bare mujoco.rollout : {t_a:.3f} s  {steps / t_a / 1e3:.1f} k steps/s  "
          f"{args.n / t_a:.1f} rollouts/s")
    print(f"(b) acroban oracle      : {t_b:.3f} s  {steps / t_b / 1e3:.1f} k steps/s  "
          f"{args.n / t_b:.1f} rollouts/s")

    print(f"CPU time (all threads)  : (a) {c_a:.3f} s  (b) {c_b:.3f} s  -> cpu ratio {c_b / c_a:.3f}")
    print(f"oracle 1 thread        : {t_1:.3f} s  -> speedup with {args.threads} threads: {t_1 / t_b:.2f}x")
    # the physical limit of that speedup: MuJoCo's own, on the same rollouts
    print(f"bare 1 thread          : {t_a1:.3f} s  -> mujoco's own speedup with {args.threads} threads: "
          f"{t_a1 / t_a:.2f}x (oracle/mujoco speedup {t_1 / t_b / (t_a1 / t_a):.3f})")

    # falls: a rollout that falls at t costs about t / t_end of a full one
    simulated = sum(r.sim_time for r in rf)
    expected = t_b * simulated / (args.n * args.t_end)
    print(f"falling gaits (case2)  : {sum(r.status.value == 'fell' for r in rf)}/{args.n} fell, mean time "
          f"{simulated / args.n:.2f} s of {args.t_end}; {t_f:.3f} s vs {expected:.3f} s pro rata "
          f"-> fall cost ratio {t_f / expected:.2f}")
    print(f"ratio={t_b / t_a:.3f}")


if __name__ == "__main__":
    main()
