"""``devlearn report DIR``: figures, tables and tests of a campaign directory (Markdown and HTML)."""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import ConfigError


def _targets(text: str) -> list[float]:
    try:
        return [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise ConfigError("--targets", f"expected comma-separated distances in metres, got {text!r}") from None


def add_parser(sub) -> None:
    p = sub.add_parser("report", help="write the report of a campaign directory (figures, tables, tests)",
                       description="Write the report of a campaign directory: figures, tables and tests.",
                       epilog="example:\n  devlearn report out/fig7-smoke          # out/fig7-smoke/report/report.md")
    p.add_argument("dir", help="campaign directory written by devlearn campaign")
    p.add_argument("--out", default=None, help="report directory (default: DIR/report)")
    p.add_argument("--format", choices=("md", "html", "both"), default="both", help="report format")
    p.add_argument("--targets", default="0.05,0.10,0.20,0.30", help="distance targets in metres for the runtime ECDF")
    p.add_argument("--resamples", type=int, default=2000, help="bootstrap resamples")
    p.add_argument("--seed", type=int, default=0, help="seed of the bootstrap generator")
    p.add_argument("--smooth", type=int, default=10, help="moving-average window of the fall-rate curves (iterations)")
    p.add_argument("--allow-incomplete", action="store_true",
                   help="report the whole runs when some are missing or damaged, listing those in the report "
                        "(default: refuse, naming them)")
    p.set_defaults(func=main)


def main(args) -> int:
    from ..report import make_report

    if not Path(args.dir).is_dir():
        raise ConfigError("report DIR", f"{args.dir} does not exist or is not a directory",
                          "a directory written by devlearn campaign")
    if args.resamples < 1:
        raise ConfigError("--resamples", f"must be >= 1, got {args.resamples}")
    if args.smooth < 1:
        raise ConfigError("--smooth", f"must be >= 1, got {args.smooth}")
    formats = ("md", "html") if args.format == "both" else (args.format,)
    res = make_report(args.dir, args.out, formats=formats, targets=_targets(args.targets), seed=args.seed,
                      n_resamples=args.resamples, smooth=args.smooth, allow_incomplete=args.allow_incomplete)
    print(json.dumps({"report": str(res.path), "files": sorted(res.files)}, indent=2))
    return 0
