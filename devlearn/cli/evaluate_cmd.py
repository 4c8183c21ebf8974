"""``devlearn evaluate``: one candidate through an oracle, its record printed as JSON."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .. import registry
from ..errors import ConfigError
from ..maturation import MotorSpace, get_case
from ..rundir import RunDirectory
from ..seeding import check_seed, evaluation_seeds
from ..storage import dumps
from .common import add_component_args, opts

EXAMPLE = """example:
  devlearn evaluate --params models/acroban/gaits/walk.json   # the hand-tuned gait on Acroban: 0.64 m
  devlearn evaluate --params runs/quickstart                  # a run's best gait
  devlearn evaluate --oracle synthetic --neutral"""


def add_parser(sub) -> None:
    p = sub.add_parser("evaluate", help="evaluate one candidate and print its record as JSON",
                       description="Evaluate one candidate through an oracle and print its record as JSON.",
                       epilog=EXAMPLE)
    add_component_args(p)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--params", help="a JSON file: a list of numbers, an object with 'params', or a run directory")
    src.add_argument("--neutral", action="store_true", help="every joint at its neutral angle, no motion")
    p.add_argument("--seed", type=int, default=0, help="seed of the evaluation's random stream (>= 0)")
    p.set_defaults(func=main)


def load_params(source: str) -> np.ndarray:
    """A parameter vector from a JSON file (list or {'params': [...]}) or a run directory's best.

    A run directory is checked first (:meth:`RunDirectory.check_whole`): a finished run against its
    seal, an unfinished one's log against its checkpoint; damage is refused as ``--resume`` refuses it."""
    path = Path(source)
    if path.is_dir():  # checked whole first: a damaged run's best is not its best
        rd = RunDirectory(path)
        rd.check_whole("--params")
        return rd.best()[0]
    try:
        data = json.loads(path.read_bytes())
    except FileNotFoundError:
        raise ConfigError("--params", f"file not found: {path}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError("--params", f"{path} is not valid JSON ({type(exc).__name__})") from None
    if isinstance(data, dict):
        if "params" not in data:
            raise ConfigError("--params", f"{path} has no 'params' key", "a list of numbers or {'params': [...]}")
        data = data["params"]
    try:
        return np.array(data, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError("--params", f"{path} does not hold a list of numbers") from None


def checked_params(layout, source: str) -> np.ndarray:
    """The vector of ``source`` (:func:`load_params`) for ``layout``: one finite vector inside the
    whole motor space (every joint's range, the period and phase ranges), or one line saying which
    parameters are not. The loop never asks outside it; a hand-written file may, and an oracle
    would evaluate it anyway, to a number that means nothing."""
    x = layout.validate(load_params(source), "--params")
    if x.ndim != 1:
        raise ConfigError("--params", f"expected one vector, got shape {x.shape}", f"({layout.dim},)")
    whole = MotorSpace(layout, get_case("none")).box(0.0)
    return whole.check_inside(x, layout.parameter_names(), "--params", "the motor space",
                              "every parameter inside its range (the joint table's, the period and phase ranges)")


def main(args) -> int:
    check_seed(args.seed, "--seed")
    oracle = registry.oracles.get(args.oracle)(opts(args.oracle_opt, "--oracle-opt"))
    layout = oracle.layout
    x = layout.neutral() if args.neutral else checked_params(layout, args.params)
    record = oracle.evaluate(x[None, :], evaluation_seeds(args.seed, 0, 1))[0]
    print(dumps({"oracle": args.oracle, **record.to_json()}, indent=2))
    return 0
