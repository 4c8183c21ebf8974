"""``devlearn reevaluate PATH``: a campaign's (or a run's) points re-scored under declared conditions."""

from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path
from typing import Any

from ..errors import ConfigError, stopped
from .common import opts

EXAMPLE = """example:
  devlearn reevaluate out/order-power                        # its declared [analysis.reevaluation]
  devlearn reevaluate benchmarks/results/fig7_clocks/campaigns/linear-paper \\
      --conditions-from benchmarks/order_power.toml --out out/linear-paper-reeval   # a kept study
  devlearn reevaluate runs/quickstart --condition no-lead trolley_pull=0 --rollouts 5"""


def add_parser(sub) -> None:
    p = sub.add_parser(
        "reevaluate", help="re-score each finished run's best (and its optimizer's recommendation) under conditions",
        description="Re-score the points of every finished run of a campaign (or of one run directory) under "
                    "re-evaluation conditions: oracle options, parameter jitter, K keyed rollouts each. A campaign's "
                    "conditions are its declared [analysis.reevaluation] unless --conditions-from or --condition "
                    "say otherwise. Rerunning the same command resumes.",
        epilog=EXAMPLE)
    p.add_argument("path", help="a campaign directory, or a finished run directory")
    p.add_argument("--out", default=None,
                   help="where the tables go: a directory for a campaign (default: PATH/reevaluation), a .parquet "
                        "file for a run (default: PATH/reevaluation.parquet); a kept study needs one")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--conditions-from", metavar="TOML", default=None,
                     help="the [analysis.reevaluation] table of this file (a campaign file such as "
                          "benchmarks/order_power.toml)")
    src.add_argument("--condition", nargs="+", action="append", metavar=("LABEL", "KEY=VALUE"), default=None,
                     help="a condition: its label, then the oracle options it changes (repeatable)")
    p.add_argument("--rollouts", type=int, default=None, help="K rollouts per point and condition (default: the "
                   "declaration's; 1 for --condition)")
    p.add_argument("--jitter", type=float, default=None,
                   help="parameter jitter, a fraction of each parameter's range (default: the declaration's; 0 for "
                        "--condition)")
    p.add_argument("--points", default=None, help="comma-separated: best, recommendation (default: the "
                   "declaration's; best for --condition)")
    p.add_argument("--workers", type=int, default=1, help="worker processes evaluating each batch")
    bars = p.add_mutually_exclusive_group()
    bars.add_argument("--progress", dest="progress", action="store_true", default=None, help="a progress bar")
    bars.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    p.set_defaults(func=main)


def _value(text: str) -> Any:
    """A ``KEY=VALUE`` value as TOML reads it (``0`` a number, ``true`` a boolean), else the text."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _table_from_file(path: str) -> dict:
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise ConfigError("--conditions-from", f"not found: {p}") from None
    except (UnicodeDecodeError, IsADirectoryError):
        raise ConfigError("--conditions-from", f"{p} is not a TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("--conditions-from", f"{p} is not valid TOML ({exc})") from None
    table = data.get("analysis", {}).get("reevaluation") if isinstance(data.get("analysis"), dict) else None
    if table is None:
        raise ConfigError("--conditions-from", f"{p} has no [analysis.reevaluation] table",
                          "a campaign file that declares one (benchmarks/order_power.toml)")
    return dict(table)


def reevaluation_from_args(args, declared: Any = None):
    """The :class:`~devlearn.campaign.analysis.Reevaluation` the flags ask for: ``--conditions-from``'s
    table, ``--condition``'s, or ``declared`` (a campaign's own; None: a run directory's, which has
    none), with ``--rollouts``, ``--jitter`` and ``--points`` over every condition. None when there
    is nothing to apply them to (the caller says so)."""
    from ..campaign.analysis import parse_reevaluation

    if args.conditions_from is not None:
        table, where = _table_from_file(args.conditions_from), f"{args.conditions_from}: [analysis.reevaluation]"
    elif args.condition is not None:
        table = {"conditions": [{"label": c[0], "oracle_options": {k: _value(v) for k, v in
                                                                   opts(c[1:], f"--condition {c[0]}").items()}}
                                for c in args.condition]}
        where = "--condition"
    elif declared is not None:
        table, where = declared.to_json(), "the campaign's [analysis.reevaluation]"
    else:
        return None
    if args.rollouts is not None:
        table["rollouts"] = args.rollouts
        for c in table.get("conditions", []):
            c.pop("rollouts", None)
    if args.jitter is not None:
        for c in table.get("conditions", []):
            c["jitter"] = args.jitter
    if args.points is not None:
        table["points"] = [s.strip() for s in args.points.split(",") if s.strip()]
    return parse_reevaluation(table, where)


def main(args) -> int:
    from ..campaign.analysis import analysis_from_record
    from ..campaign.directory import CAMPAIGN_FILE, CampaignDirectory
    from ..campaign.reevaluations import reevaluate_campaign, reevaluate_one
    from ..executors import cap_workers, make_executor

    path = Path(args.path)
    if not path.is_dir():
        raise ConfigError("reevaluate PATH", f"{path} does not exist or is not a directory",
                          "a campaign directory or a finished run directory")
    if args.workers < 1:
        raise ConfigError("--workers", f"must be an integer >= 1, got {args.workers}")
    campaign = (path / CAMPAIGN_FILE).is_file()
    declared = None
    if campaign:
        analysis = analysis_from_record(CampaignDirectory(path).record())
        declared = None if analysis is None else analysis.reevaluation
    reevaluation = reevaluation_from_args(args, declared)
    if reevaluation is None:
        raise ConfigError("reevaluate", f"{path} declares no [analysis.reevaluation]" if campaign else
                          f"{path} is a run directory, which declares no re-evaluation",
                          "--conditions-from FILE (a campaign file's [analysis.reevaluation]) or --condition LABEL "
                          "KEY=VALUE")
    workers = cap_workers(args.workers)
    executor = make_executor(workers)
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    bar = None
    try:
        if campaign:
            runs = CampaignDirectory(path).record().get("runs", [])
            if progress:
                from tqdm.auto import tqdm

                bar = tqdm(total=len(runs), desc="reevaluate", unit="run", dynamic_ncols=True)
            result = reevaluate_campaign(path, reevaluation, out=args.out, executor=executor, chunks=workers,
                                         on_run=None if bar is None else lambda _run, _outcome: bar.update(1))
        else:
            result = reevaluate_one(path, reevaluation, out=args.out, executor=executor, chunks=workers)
    except KeyboardInterrupt as exc:  # the tables written so far are whole: a rerun keeps them
        word, code = stopped(exc)
        print(f"devlearn: {word}; rerun the same command to resume", file=sys.stderr)
        return code
    finally:
        if bar is not None:
            bar.close()
        executor.shutdown()
    print(json.dumps({"path": str(path), **result.to_json(), "table": str(result.out)}, indent=2))
    if result.skipped:
        print(f"devlearn: {len(result.skipped)} runs not re-evaluated (see \"skipped\"); rerun the same command "
              "once they are finished or repaired", file=sys.stderr)
    return 0
