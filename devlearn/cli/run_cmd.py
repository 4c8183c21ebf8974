"""``devlearn run``: one developmental run into a run directory, with a progress bar."""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..errors import ConfigError
from ..executors import default_workers
from ..narrative import OUTCOME_PREFIX, describe
from ..objectives import OBJECTIVES
from ..run import RunConfig, build, run
from ..track import TRACKERS, RunSink
from .common import add_backend_arg, add_component_args, backend_options, opts

EXAMPLE = """example:
  devlearn run --case case4 --iterations 30 --out runs/quickstart   # Acroban, 200 + 30 x 30 rollouts
  devlearn run --oracle synthetic --iterations 30 --out runs/try    # the analytic stand-in: seconds
  devlearn run --case case3 --curriculum trolley-withdrawal --out runs/alone   # then without the trolley
  devlearn run --objective distance --objective cost_of_transport --combine pareto --optimizer nsga2 --out runs/mo

--iterations counts learning iterations after iteration 0 (the optimizer's first batch): the
summary reports the number asked, and "batches" counts iteration 0 too."""


def add_parser(sub) -> None:
    p = sub.add_parser("run", help="run one (oracle, optimizer, schedule, case) into a run directory",
                       description="Run one developmental learning run into --out (resumable with --resume).",
                       epilog=EXAMPLE)
    add_component_args(p)
    add_backend_arg(p)
    p.add_argument("--optimizer", default="hill-climber", help="optimizer name (see devlearn list)")
    p.add_argument("--optimizer-opt", action="append", metavar="KEY=VALUE", default=[],
                   help="optimizer option (repeatable)")
    p.add_argument("--schedule", default=None,
                   help="maturational clock (see devlearn list; default: the oracle's own, gradient, the paper's; "
                        "linear for arm, whose cost has no scale the gradient clock could read)")
    p.add_argument("--schedule-opt", action="append", metavar="KEY=VALUE", default=[],
                   help="schedule option (repeatable)")
    p.add_argument("--objective", action="append", metavar="NAME", default=[],
                   help="an objective, the first the primary one (repeatable; default: distance). Built in: "
                        + ", ".join(OBJECTIVES) + "; or max:METRIC / min:METRIC")
    p.add_argument("--combine", default=None, choices=("weighted", "lexicographic", "pareto"),
                   help="how several objectives are combined (default weighted; pareto needs a multi-objective optimizer)")
    p.add_argument("--weights", default=None, metavar="W1,W2,...", help="weighted: one per objective, the first 1")
    p.add_argument("--tolerances", default=None, metavar="T1,...", help="lexicographic: one per objective but the last")
    p.add_argument("--curriculum", default="fixed", help="objective schedule (see devlearn list; default: one fixed task)")
    p.add_argument("--curriculum-opt", action="append", metavar="KEY=VALUE", default=[],
                   help="curriculum option (repeatable)")
    p.add_argument("--case", default="case1", help="maturation case: case1..case4, none, or alpha=A,beta=B,D=N")
    p.add_argument("--iterations", type=int, default=None,
                   help="learning iterations after iteration 0 (default: 300 when --evaluations is not given)")
    p.add_argument("--evaluations", type=int, default=None,
                   help="rollout budget, at least the optimizer's first batch (alternative or extra stop)")
    p.add_argument("--seed", type=int, default=0, help="seed of every random stream of the run")
    p.add_argument("--workers", type=int, default=None,
                   help="processes evaluating each batch, at most the CPU count (default: one per CPU, the fastest "
                        "layout measured by benchmarks/rollout_speed.py; 1 evaluates in this process)")
    p.add_argument("--fall-penalty", type=float, default=None,
                   help="loss of a fall = penalty - distance (default: 5 fitness scales of the oracle; 1.9 m on Acroban)")
    p.add_argument("--out", required=True, help="run directory (new or empty, or existing with --resume)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its checkpoint")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress (default: a bar on a terminal, a plain line every 30 s otherwise)")
    add_track_arg(p)
    p.set_defaults(func=main)


def add_track_arg(p) -> None:
    p.add_argument("--track", choices=TRACKERS, default=None,
                   help="follow the run in a tracker: mlflow logs its config, each iteration's figures and its "
                        "summary (MLFLOW_TRACKING_URI, default ./mlruns); the records do not change")


@contextmanager
def tracked(sink: RunSink | None) -> Iterator[None]:
    """End the tracker's run with the run: finished, killed (Ctrl-C) or failed."""
    if sink is None:
        yield
        return
    try:
        yield
    except KeyboardInterrupt:
        sink.finish("KILLED")
        raise
    except BaseException:
        sink.finish("FAILED")
        raise
    sink.finish("FINISHED")


def objective_args(args) -> dict:
    """The ``objectives`` options of the command line ({} when none given: the distance alone)."""
    out: dict = {}
    if args.objective:
        out["names"] = args.objective
    for key in ("combine", "weights", "tolerances"):
        if getattr(args, key) is not None:
            out[key] = getattr(args, key)
    return out


def best_metrics(rd) -> dict:
    """The metrics of the run's best record (``best.json``), {} when nothing stood."""
    try:
        _, best = rd.best()
    except ConfigError:  # no best.json: nothing ended with a finite loss
        return {}
    return {} if best.get("fallen") else dict(best.get("metrics") or {})


def schedule_of(args) -> str:
    """``--schedule``, or the oracle's declared default (:attr:`Oracle.default_schedule`): a clock
    that suits its fitness (the gradient clock reads a walk's slope in body sizes; the arm's cost
    has no such scale), recorded in the manifest like a named one."""
    if args.schedule is not None:
        return args.schedule
    from ..registry import oracles

    return oracles.get(args.oracle).default_schedule


def main(args) -> int:
    workers = default_workers() if args.workers is None else args.workers
    if workers < 1:
        raise ConfigError("--workers", f"must be >= 1, got {workers}")
    iterations = args.iterations
    if iterations is None and args.evaluations is None:
        iterations = 300
    config = RunConfig(
        oracle=args.oracle, optimizer=args.optimizer, schedule=schedule_of(args), case=args.case,
        iterations=iterations, evaluations=args.evaluations, seed=args.seed,
        oracle_options=backend_options(args.backend, opts(args.oracle_opt, "--oracle-opt"), args.oracle),
        optimizer_options=opts(args.optimizer_opt, "--optimizer-opt"),
        schedule_options=opts(args.schedule_opt, "--schedule-opt"),
        fall_penalty=args.fall_penalty,
        objectives=objective_args(args), curriculum=args.curriculum,
        curriculum_options=opts(args.curriculum_opt, "--curriculum-opt"),
    )
    sink = None
    if args.track:
        from ..track import make_tracker

        build(config)  # bad input is refused before a tracker opens its store
        sink = make_tracker(args.track).sink(Path(args.out).name, config.to_json(), Path(args.out))
    with tracked(sink):
        rd = run(config, args.out, workers=workers, resume=args.resume, progress=not args.no_progress,
                 on_iteration=None if sink is None else sink.on_iteration)
    unsealed = ("; it has no seal.json (finished before runs were sealed): its checkpoint, log and results "
                "were checked instead") if rd.unsealed else ""
    if rd.rewritten:
        how = "did not read back" if rd.unsealed else "differed from the run's seal"
        print(f"devlearn: {rd.path}: {', '.join(rd.rewritten)} {how}; rewritten from the checkpoint", file=sys.stderr)
    if rd.was_complete:
        print(f"devlearn: {rd.path} was already complete: nothing was run; its summary follows "
              f"(a new --out runs again){unsealed}", file=sys.stderr)
    summary = rd.summary()
    print(json.dumps({"out": str(rd.path), **summary}, indent=2))
    comps = build(config)
    for line in describe(summary, comps.oracle, comps.motor_space, best_metrics=best_metrics(rd)):
        print(f"{OUTCOME_PREFIX}{line}", file=sys.stderr)
    return 0
