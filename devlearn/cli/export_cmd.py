"""``devlearn export DIR --format ioh|coco --out OUT``: a campaign's traces for IOHanalyzer,
iohinspector or cocopp, with psi, the released joints and the fall share in extra columns."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..errors import ConfigError

EXAMPLE = """example:
  devlearn export out/fig7-smoke --format ioh --out out/fig7-ioh     # IOHanalyzer (zip it), iohinspector
  devlearn export out/fig7-smoke --format coco --out out/fig7-coco   # then: python -m cocopp out/fig7-coco/*/

One function per (robot and task, case), one algorithm per optimizer (with the schedule, curriculum
and variant when the grid has those axes), one run per seed; see docs/campaigns.md."""


def _targets(text: str | None) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        return tuple(float(t) for t in text.split(",") if t.strip())
    except ValueError:
        raise ConfigError("--targets", f"expected comma-separated numbers, got {text!r}",
                          "values in the score's unit, e.g. 0.05,0.1,0.3 for a walk") from None


def add_parser(sub) -> None:
    p = sub.add_parser("export", help="write a campaign's traces in IOHprofiler's or COCO's format",
                       description="Write a campaign directory's traces in IOHprofiler's format (IOHanalyzer, "
                                   "iohinspector) or COCO's exdata (cocopp), with psi, released joints and the "
                                   "fall share in extra columns. A kept campaign (its iterations table alone) exports too.",
                       epilog=EXAMPLE)
    p.add_argument("dir", help="campaign directory written by devlearn campaign")
    p.add_argument("--format", required=True, choices=("ioh", "coco"), help="ioh: IOHprofiler's; coco: COCO's exdata")
    p.add_argument("--out", required=True, help="output directory (new, empty, or an earlier export: replaced)")
    p.add_argument("--targets", default=None, metavar="T1,T2,...",
                   help="coco: targets in the score's unit, the hardest one COCO's optimum (default for a walk: 0.05,0.1,0.3 m)")
    p.add_argument("--allow-incomplete", action="store_true",
                   help="export the whole runs when some are missing or damaged (default: refuse, naming them)")
    p.set_defaults(func=main)


def main(args) -> int:
    from ..export import export_campaign

    if not Path(args.dir).is_dir():
        raise ConfigError("export DIR", f"{args.dir} does not exist or is not a directory",
                          "a directory written by devlearn campaign")
    res = export_campaign(args.dir, args.format, args.out, targets=_targets(args.targets),
                          allow_incomplete=args.allow_incomplete)
    if res.missing:
        print(f"devlearn: exported {res.runs} runs; {len(res.missing)} missing or damaged runs are left out",
              file=sys.stderr)
    print(json.dumps(res.to_json(), indent=2))
    return 0
