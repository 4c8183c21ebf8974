"""What an Acroban rollout costs in instructions, counted by Valgrind's callgrind.

Wall and CPU times on a shared VM move by 20 % within an hour (``rollout_speed.py`` and its six
runs), which is more than most of the changes they are asked to judge. An instruction count does
not move: the same work gives the same count, whatever else the host runs. It is not a time (a
cache miss or a slow ``pow`` costs more than an add), so this script complements
``rollout_speed.py``; it does not replace it.

Each workload runs in a child Python under ``valgrind --tool=callgrind``, once with one block of
``--n`` gaits evaluated and once with two, after the same set-up; the difference of the two
counts is exactly one block. The gaits are ``rollout_speed.py``'s: case 1 at psi = 2, none falls,
so every rollout is a full ``t_end`` plus the settle time. A block of 15 is what each of the two
processes of the default layout evaluates per hill-climber iteration.

1. the shipped model against the reference model of ``benchmarks/reference/`` (2 ms steps), both
   through the oracle on one thread (target: >= 2.5);
2. the oracle against bare ``mujoco.rollout`` on the shipped model (no hooks, no trolley feedback,
   no metrics; target <= 1.10);
3. where the oracle's instructions go: MuJoCo's step by stage (inclusive counts of its functions),
   the CPG's numpy ``power`` (the Bezier basis of ``devlearn.primitives``), and the rest (Python,
   numpy, the batch's copies).

The last line is ``ratio=<reference / shipped instructions per rollout>``.

    python benchmarks/rollout_instructions.py [--n 15] [--jobs 2] [--out FILE]   # ~10 min on 2 cores

Needs ``valgrind`` on the PATH (Debian/Ubuntu: ``apt install valgrind``).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

KINDS = ("shipped", "reference", "bare")

# (label, callgrind function name): inclusive counts of MuJoCo's stages, nested as printed
STAGES = (
    ("MuJoCo's step (mj_step)", "mj_step", 0),
    ("constraint solver (mj_fwdConstraint)", "mj_fwdConstraint", 1),
    ("position stage (mj_fwdPosition)", "mj_fwdPosition", 1),
    ("make constraints (mj_makeConstraint)", "mj_makeConstraint", 2),
    ("mass matrix factorisation (mj_factorM)", "mj_factorM", 2),
    ("collision (mj_collision)", "mj_collision", 2),
    ("implicitfast's second factorisation (mj_implicitSkip)", "mj_implicitSkip", 1),
    ("velocity stage (mj_fwdVelocity)", "mj_fwdVelocity", 1),
    ("sensors (mj_computeSensor)", "mj_computeSensor", 1),
    ("CPG targets: numpy power (DOUBLE_power)", "DOUBLE_power", 0),
)


def child(kind: str, blocks: int, n: int) -> None:
    """The measured workload: set up, warm up, then ``blocks`` blocks of ``n`` rollouts."""
    import numpy as np

    from benchmarks.fidelity import REFERENCE, build_oracle
    from benchmarks.rollout_speed import bare_rollout
    from devlearn import registry
    from devlearn.maturation import MotorSpace, get_case
    from devlearn.seeding import evaluation_seeds

    shipped = registry.oracles.get("acroban")({"threads": 1})
    x = MotorSpace(shipped.layout, get_case("case1")).box(2.0).uniform(np.random.default_rng(0), n)
    seeds = evaluation_seeds(0, 0, n)
    with tempfile.TemporaryDirectory() as tmp:
        oracle = build_oracle(REFERENCE, {}, Path(tmp), "reference", threads=1) if kind == "reference" else shipped
        oracle.evaluate(x[:1], seeds[:1])  # compiles, and imports what a first rollout imports
        work = bare_rollout(shipped, x, 1) if kind == "bare" else (lambda: oracle.evaluate(x, seeds))
        for _ in range(blocks):
            work()


def counts(path: Path) -> dict[str, int]:
    """Total and inclusive instruction counts of the functions of :data:`STAGES` in a callgrind file."""
    text = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", str(path)],
                          capture_output=True, text=True, check=True).stdout
    out: dict[str, int] = {}
    total = re.search(r"^\s*([\d,]+)\s.*PROGRAM TOTALS", text, re.M)
    if total is None:
        raise SystemExit(f"rollout_instructions.py: no total in {path}; was callgrind's run complete?")
    out["total"] = int(total.group(1).replace(",", ""))
    for name in [s[1] for s in STAGES] + ["mjb_rollout"]:
        m = re.search(rf"^\s*([\d,]+)\s.*:{name}(?:\.llvm\.\d+)?\s", text, re.M)
        out[name] = int(m.group(1).replace(",", "")) if m else 0
    return out


def measure(kind: str, blocks: int, n: int, tmp: Path) -> dict[str, int]:
    out = tmp / f"{kind}-{blocks}.callgrind"
    env = dict(os.environ, PYTHONHASHSEED="0", MUJOCO_GL="egl")
    cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
           os.path.realpath(sys.executable), str(Path(__file__).resolve()), "--child", kind, str(blocks), str(n)]
    run = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if run.returncode != 0:
        tail = (run.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise SystemExit(f"rollout_instructions.py: the {kind} workload failed under valgrind: {tail}")
    return counts(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=15, help="gaits per block (default 15: one process's share of 30)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="valgrind runs at once")
    ap.add_argument("--out", help="also write the report here")
    ap.add_argument("--child", nargs=3, metavar=("KIND", "BLOCKS", "N"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        kind, blocks, n = args.child
        child(kind, int(blocks), int(n))
        return
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        raise SystemExit("rollout_instructions.py: needs valgrind and callgrind_annotate on the PATH "
                         "(Debian/Ubuntu: apt install valgrind)")
    if args.n < 1:
        raise SystemExit(f"rollout_instructions.py: --n must be >= 1, got {args.n}")
    from benchmarks._report import Report

    report = Report("rollout_instructions.py")
    say = report.say
    with tempfile.TemporaryDirectory() as tmp:
        jobs = [(kind, blocks) for kind in KINDS for blocks in (1, 2)]
        with ThreadPoolExecutor(max(1, args.jobs)) as pool:
            got = dict(zip(jobs, pool.map(lambda j: measure(j[0], j[1], args.n, Path(tmp)), jobs)))
    one = {kind: {k: got[(kind, 2)][k] - got[(kind, 1)][k] for k in got[(kind, 1)]} for kind in KINDS}
    per = {kind: one[kind]["total"] / args.n for kind in KINDS}
    say(f"instructions per rollout (callgrind), {args.n} case-1 gaits at psi = 2 in one block, one thread")
    say(f"  reference model (2 ms)      {per['reference'] / 1e6:8.1f} M")
    say(f"  shipped model               {per['shipped'] / 1e6:8.1f} M   -> {per['reference'] / per['shipped']:.2f}x "
        "fewer (target >= 2.5)")
    say(f"  bare mujoco.rollout         {per['bare'] / 1e6:8.1f} M   -> oracle / bare = "
        f"{per['shipped'] / per['bare']:.3f} (target <= 1.10)")
    sh = one["shipped"]
    say("where the shipped oracle's instructions go (share of one block)")
    for label, name, depth in STAGES:
        say(f"  {'  ' * depth}{label:{58 - 2 * depth}s} {sh[name] / sh['total']:6.1%}")
    rest = sh["total"] - sh["mjb_rollout"] - sh["DOUBLE_power"]
    say(f"  {'the rest outside MuJoCo (Python, numpy, copies)':58s} {rest / sh['total']:6.1%}")
    say(f"ratio={per['reference'] / per['shipped']:.3f}")
    report.save(args.out)


if __name__ == "__main__":
    main()
