"""``devlearn run``: one developmental run into a run directory, with a progress bar."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..errors import ConfigError
from ..run import RunConfig, run
from .common import add_component_args, opts


def add_parser(sub) -> None:
    p = sub.add_parser("run", help="run one (oracle, optimizer, schedule, case) into a run directory")
    add_component_args(p)
    p.add_argument("--optimizer", default="hill-climber")
    p.add_argument("--optimizer-opt", action="append", metavar="KEY=VALUE", default=[])
    p.add_argument("--schedule", default="gradient")
    p.add_argument("--schedule-opt", action="append", metavar="KEY=VALUE", default=[])
    p.add_argument("--case", default="case1", help="maturation case: case1..case4, none, or alpha=A,beta=B,D=N")
    p.add_argument("--iterations", type=int, default=None, help="learning iterations after iteration 0 (default 300)")
    p.add_argument("--evaluations", type=int, default=None, help="rollout budget (alternative or extra stop)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=1, help="processes evaluating each batch")
    p.add_argument("--fall-penalty", type=float, default=None,
                   help="loss of a fall = penalty - distance (m); default: the oracle's fitness scale")
    p.add_argument("--out", required=True, help="run directory (new or empty, or existing with --resume)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its checkpoint")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=main)


def main(args) -> int:
    iterations = args.iterations
    if iterations is None and args.evaluations is None:
        iterations = 300
    if args.workers < 1:
        raise ConfigError("--workers", f"must be >= 1, got {args.workers}")
    config = RunConfig(
        oracle=args.oracle, optimizer=args.optimizer, schedule=args.schedule, case=args.case,
        iterations=iterations, evaluations=args.evaluations, seed=args.seed,
        oracle_options=opts(args.oracle_opt, "--oracle-opt"),
        optimizer_options=opts(args.optimizer_opt, "--optimizer-opt"),
        schedule_options=opts(args.schedule_opt, "--schedule-opt"),
        fall_penalty=args.fall_penalty,
    )
    progress = not args.no_progress and sys.stderr.isatty()
    rd = run(config, args.out, workers=args.workers, resume=args.resume, progress=progress)
    summary = json.loads((Path(rd.path) / "summary.json").read_text())
    print(json.dumps({"out": str(rd.path), **summary}, indent=2))
    return 0
