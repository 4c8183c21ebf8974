"""Argument helpers shared by sub-commands."""

from __future__ import annotations

import argparse

from ..options import parse_pairs

DEFAULT_ORACLE = "acroban"  # the main job; every command defaults to it


def add_component_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--oracle", default=DEFAULT_ORACLE, help="oracle name (see devlearn list)")
    p.add_argument("--oracle-opt", action="append", metavar="KEY=VALUE", default=[], help="oracle option (repeatable)")


def opts(values: list[str], field: str) -> dict[str, str]:
    return parse_pairs(values, field)
