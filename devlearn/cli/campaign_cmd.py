"""``devlearn campaign FILE --out DIR``: run (or resume) a benchmark campaign."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..campaign.spec import EXECUTORS, MAX_RUNS
from ..errors import ConfigError
from ..track import TRACKERS
from .common import add_backend_arg, backend_options, opts

EXAMPLE = """example:
  devlearn campaign benchmarks/paper_fig7.toml --profile smoke --out out/fig7-smoke   # seconds
  devlearn campaign benchmarks/paper_fig7.toml --profile quick --workers 2 --out out/fig7-quick"""


def read_campaign_text(path: str) -> str:
    """The campaign file's text; a directory, a binary file or an unreadable one is one line."""
    p = Path(path)
    if p.is_dir():
        raise ConfigError("campaign file", f"{p} is a directory", "a campaign TOML file (see benchmarks/)")
    try:
        return p.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ConfigError("campaign file", f"not found: {p}") from None
    except UnicodeDecodeError:
        raise ConfigError("campaign file", f"{p} is not a text file (not UTF-8)", "a campaign TOML file") from None


def add_parser(sub) -> None:
    p = sub.add_parser(
        "campaign", help="run or resume a campaign file (optimizers x cases x seeds) into a directory",
        description="Run every run of a campaign file into --out. Rerunning the same command resumes: finished "
                    "runs are checked (and repaired if damaged), unfinished ones continue from their last checkpoint.",
        epilog=EXAMPLE)
    p.add_argument("file", help="campaign TOML file (see benchmarks/ and docs/campaigns.md)")
    p.add_argument("--out", required=True, help="campaign directory (new, or one this campaign started)")
    p.add_argument("--profile", default=None, help="size: smoke, quick or paper, as the file defines (default: paper)")
    p.add_argument("--oracle", default=None, help="replace the file's oracle (its options are dropped; default: the file's)")
    p.add_argument("--oracle-opt", action="append", metavar="KEY=VALUE", default=[], help="oracle option (repeatable)")
    add_backend_arg(p, "; gpu also gathers the runs' batches into one block (--executor gather, every run at once, "
                       "unless --executor or --parallel-runs say otherwise)")
    p.add_argument("--executor", choices=EXECUTORS, default=None,
                   help="execution engine (default: the file's); gather: the parallel runs' batches in one oracle call")
    p.add_argument("--scheduler", default=None, help="dask: address of a running scheduler (default: start a LocalCluster)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes (local pool, or LocalCluster size; at most the CPU count; default: the file's)")
    p.add_argument("--parallel-runs", type=int, default=None, help="runs driven at once, sharing the workers")
    p.add_argument("--chunks", type=int, default=None, help="chunks per batch (default: one per worker)")
    p.add_argument("--max-runs", type=int, default=MAX_RUNS,
                   help="refuse a grid of more runs than this (a typo such as seeds = 100000 would start a day of work)")
    p.add_argument("--track", choices=TRACKERS, default=None,
                   help="follow each run in a tracker: mlflow, one MLflow run per run in an experiment named after "
                        "the campaign (MLFLOW_TRACKING_URI, default ./mlruns); the records do not change")
    bars = p.add_mutually_exclusive_group()
    bars.add_argument("--progress", dest="progress", action="store_true", default=None, help="progress bars")
    bars.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bars")
    p.set_defaults(func=main)


def execution_from_args(base, args):
    """The file's execution with the command line's overrides: ``--scheduler`` implies dask,
    ``--executor local`` or ``gather`` drops a scheduler address of the file."""
    executor = args.executor or ("dask" if args.scheduler else None)
    scheduler = "" if executor in ("local", "gather") else args.scheduler
    return base.replace(executor=executor, workers=args.workers, parallel_runs=args.parallel_runs, chunks=args.chunks,
                        scheduler=scheduler)


def main(args) -> int:
    from ..campaign import CampaignInterrupted, load_campaign, run_campaign

    if args.max_runs < 1:
        raise ConfigError("--max-runs", f"must be an integer >= 1, got {args.max_runs}")
    text = read_campaign_text(args.file)
    oracle = args.oracle
    if args.backend is not None and oracle is None:  # the file's oracle decides what --backend means
        oracle = load_campaign(args.file, profile=args.profile).oracle
    oracle_options = backend_options(args.backend, opts(args.oracle_opt, "--oracle-opt"), oracle)
    campaign = load_campaign(args.file, profile=args.profile, oracle=args.oracle, oracle_options=oracle_options or None)
    campaign.check_size(args.max_runs)  # from the axes: a refusal comes before any run is built
    if args.backend == "gpu" and args.executor is None:  # one block per iteration for every run: fill the device
        args.executor = "gather"
        if args.parallel_runs is None:
            args.parallel_runs = campaign.n_runs
    print(f"devlearn: campaign {campaign.name} (profile {campaign.profile}): {campaign.n_runs} runs = "
          f"{campaign.size_text()}", file=sys.stderr, flush=True)
    execution = execution_from_args(campaign.execution, args)
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    track = None
    if args.track:
        from ..track import make_tracker

        campaign.validate()  # bad input is refused before a tracker opens its store
        track = make_tracker(args.track, experiment=campaign.name)
    try:
        result = run_campaign(campaign, args.out, execution=execution, progress=progress,
                              source_text=text, max_runs=args.max_runs, track=track)
    except CampaignInterrupted as exc:
        print(f"devlearn: {exc}", file=sys.stderr)
        return exc.exit_status
    print(json.dumps({"campaign": campaign.name, "profile": campaign.profile, **result.to_json()}, indent=2))
    reevaluation_error = result.reevaluation is not None and "error" in result.reevaluation
    if reevaluation_error:
        print(f"devlearn: re-evaluation not done: {result.reevaluation['error']}", file=sys.stderr)  # type: ignore[index]
    if result.failed:
        for run_id, err in result.failed.items():
            print(f"devlearn: run {run_id} failed: {err}", file=sys.stderr)
        print("devlearn: rerun the same command to retry the failed runs", file=sys.stderr)
        return 1
    return 1 if reevaluation_error else 0
