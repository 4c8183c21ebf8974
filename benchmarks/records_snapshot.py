"""Snapshot the records of fixed candidates, to prove a refactoring leaves them bit-identical.

Evaluates 22 fixed Acroban candidates (random gaits of cases 1-4 and none at several psi, falling
ones included, the example gait ``models/acroban/gaits/walk.json`` and one that cannot be built)
under the default and two other option sets, plus the small biped of ``tests/test_mjcf_oracle.py``
(stable and unstable), and pickles every (fitness, status, sim_time, metrics).

    python benchmarks/records_snapshot.py save before.pkl     # on the old code
    python benchmarks/records_snapshot.py save after.pkl      # on the new code
    python benchmarks/records_snapshot.py compare before.pkl after.pkl   # exact equality, NaN == NaN

A metric the new records add (a key the old ones lack) is not a difference: every old field must
stay identical, and the added keys are listed apart, so that a new measure can join the records
without hiding a change in an old one. A metric the new records lost is a difference.
"""
import argparse
import importlib.util
import json
import math
import pickle
import sys
import tempfile
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from devlearn import registry
from devlearn.maturation import MotorSpace, get_case
from devlearn.seeding import evaluation_seeds

ROOT = Path(__file__).resolve().parent.parent


def _rows(records) -> list:
    return [(r.fitness, r.outcome, r.sim_time, dict(r.metrics)) for r in records]


def _test_biped():
    """The small biped of tests/test_mjcf_oracle.py (module loaded from its file)."""
    spec = importlib.util.spec_from_file_location("test_mjcf_oracle", ROOT / "tests" / "test_mjcf_oracle.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def snapshot() -> dict:
    out = {}
    ac = registry.oracles.get("acroban")({"threads": 2})
    rng = np.random.default_rng(2024)
    cells = (("case1", 0.0, 3), ("case2", 0.0, 4), ("case3", 1.0, 4), ("case3", 3.0, 3), ("case4", 2.0, 3), ("none", 0.0, 3))
    xs = [MotorSpace(ac.layout, get_case(case)).box(psi).uniform(rng, n) for case, psi, n in cells]
    xs.append(np.array(json.loads((ROOT / "models/acroban/gaits/walk.json").read_text())["params"])[None])
    bad = ac.layout.neutral().copy()
    bad[0] = -1.0  # a negative period: an error record
    X = np.vstack([*xs, bad[None]])
    out["acroban"] = _rows(ac.evaluate(X, evaluation_seeds(0, 0, len(X))))
    variants = ({"trolley_speed": 0.1, "settle_time": 0.0, "t_end": 3.0},
                {"servo_rate": None, "t_end": 2.0, "grip_strength": 5.0, "support_limit": 0.05, "max_block": 3})
    for opts in variants:
        o = registry.oracles.get("acroban")({"threads": 2, **opts})
        out[json.dumps(opts)] = _rows(o.evaluate(X[:8], evaluation_seeds(0, 0, 8)))
    tm = _test_biped()
    o = registry.oracles.get("mjcf")({"joints": str(tm.write_robot(Path(tempfile.mkdtemp()))), "t_end": 1.0, "threads": 1})
    Xs = np.vstack([MotorSpace(o.layout, get_case("none")).box(0.0).uniform(np.random.default_rng(5), 8),
                    o.layout.neutral()[None],
                    MotorSpace(o.layout, get_case("case1")).box(0.0).uniform(np.random.default_rng(6), 3)])
    unstable = tm.write_robot(Path(tempfile.mkdtemp()), dt=0.02, integrator="Euler", kp=1e6, frc=1e6)
    u = registry.oracles.get("mjcf")({"joints": str(unstable), "t_end": 2.0, "threads": 1})
    out["unstable"] = _rows(u.evaluate(Xs, evaluation_seeds(0, 0, len(Xs))))
    out["stickbot"] = _rows(o.evaluate(Xs, evaluation_seeds(0, 0, len(Xs))))
    for k, v in out.items():
        print(k, [s for _, s, _, _ in v])
    return out


def same(x, y) -> bool:
    """Exact equality, NaN == NaN; a dict ``y`` may hold keys ``x`` lacks (added metrics)."""
    if isinstance(x, float) and isinstance(y, float):
        return (math.isnan(x) and math.isnan(y)) or x == y
    if isinstance(x, dict):
        return isinstance(y, dict) and x.keys() <= y.keys() and all(same(x[k], y[k]) for k in x)
    if isinstance(x, (list, tuple)):
        return len(x) == len(y) and all(same(u, v) for u, v in zip(x, y))
    return x == y


def added_keys(x, y) -> set:
    """The metric names record ``y`` holds and the older ``x`` does not."""
    return set(y[3]) - set(x[3])


def compare(a: dict, b: dict) -> int:
    assert a.keys() == b.keys(), (a.keys(), b.keys())
    bad = 0
    added: dict[str, int] = {}
    for k in a:
        assert len(a[k]) == len(b[k]), k
        for i, (x, y) in enumerate(zip(a[k], b[k])):
            if not same(x, y):
                bad += 1
                print("DIFF", k, i, x, y)
            for name in added_keys(x, y):
                added[name] = added.get(name, 0) + 1
    for name, n in sorted(added.items()):
        print(f"added metric {name}: in {n} records")
    print("records:", sum(len(v) for v in a.values()), "differences:", bad)
    return bad


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    sub.add_parser("save", help="evaluate the fixed candidates and pickle their records").add_argument("out")
    cmp = sub.add_parser("compare", help="exit 1 when two snapshots differ in any record (NaN == NaN)")
    cmp.add_argument("before")
    cmp.add_argument("after")
    args = ap.parse_args()
    if args.command == "save":
        with open(args.out, "wb") as f:
            pickle.dump(snapshot(), f)
    else:
        with open(args.before, "rb") as fa, open(args.after, "rb") as fb:
            sys.exit(1 if compare(pickle.load(fa), pickle.load(fb)) else 0)


if __name__ == "__main__":
    main()
