"""Strict, typed options for every registered component.

Each optimizer, schedule and oracle declares its options as a frozen dataclass (its ``Options``
attribute). :func:`build_options` turns a mapping -- from Python, a TOML campaign file or the CLI's
``key=value`` strings -- into that dataclass: an unknown key is an error listing the accepted ones
(never ``kwargs.get`` swallowing a typo), a value is converted to the field's declared type, and the
dataclass's ``__post_init__`` validates ranges.

A ``Literal`` field's choices are checked here and nowhere else, on both ways in: a mapping's
values as they are converted, and an options instance handed to a component as it is (the
dataclasses' ``__post_init__`` does not repeat the check, so constructing one directly with a
bad choice fails where a component receives it).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping, Sequence
from typing import Any, Literal, TypeVar, get_args, get_origin

from .errors import ConfigError

OptionsT = TypeVar("OptionsT")


def parse_pairs(pairs: Sequence[str] | None, field: str) -> dict[str, str]:
    """Parse CLI ``key=value`` strings into a dict of strings."""
    out: dict[str, str] = {}
    for pair in pairs or ():
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise ConfigError(field, f"expected key=value, got {pair!r}")
        out[key.strip()] = value.strip()
    return out


def _check_choice(value: Any, tp: Any, field: str) -> Any:
    """``value`` if it is one of the ``Literal`` type ``tp``'s choices, else a ConfigError."""
    choices = get_args(tp)
    if value not in choices:
        raise ConfigError(field, f"invalid value {value!r}", [str(c) for c in choices])
    return value


def _check_literal_fields(options: Any, owner: str) -> None:
    """The ``Literal`` rule on an options instance that did not come through :func:`_convert`:
    each field typed ``Literal[...]`` (or ``Literal[...] | None``) holds one of its choices."""
    hints = typing.get_type_hints(type(options))
    for f in dataclasses.fields(options):
        tp = hints.get(f.name)
        value = getattr(options, f.name)
        if get_origin(tp) in (typing.Union, types.UnionType):
            if value is None and type(None) in get_args(tp):
                continue
            literals = [a for a in get_args(tp) if get_origin(a) is Literal]
            tp = Literal[tuple(c for a in literals for c in get_args(a))] if literals else None
        if get_origin(tp) is Literal:
            _check_choice(value, tp, f"{owner} option {f.name!r}")


def _convert(value: Any, tp: Any, field: str) -> Any:
    origin = get_origin(tp)
    if origin is Literal:
        return _check_choice(value, tp, field)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in get_args(tp) if a is not type(None)]
        if value is None or (isinstance(value, str) and value.lower() in ("none", "null", "")):
            if type(None) in get_args(tp):
                return None
        last: ConfigError | None = None
        for arg in args:
            try:
                return _convert(value, arg, field)
            except ConfigError as exc:
                last = exc
        assert last is not None
        raise last
    if origin in (tuple, list):
        items = value.split(",") if isinstance(value, str) else list(value)
        item_args = get_args(tp)
        item_tp = item_args[0] if item_args else str
        converted: list[Any] = [_convert(v.strip() if isinstance(v, str) else v, item_tp, field) for v in items]
        return tuple(converted) if origin is tuple else converted
    if tp is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "1", "yes", "on"):
            return True
        if isinstance(value, str) and value.lower() in ("false", "0", "no", "off"):
            return False
        raise ConfigError(field, f"invalid boolean {value!r}", "true, false")
    if tp is int:
        if isinstance(value, bool) or (isinstance(value, float) and not value.is_integer()):
            raise ConfigError(field, f"expected an integer, got {value!r}")
        try:
            return int(value)
        except (TypeError, ValueError):
            raise ConfigError(field, f"expected an integer, got {value!r}") from None
    if tp is float:
        if isinstance(value, bool):
            raise ConfigError(field, f"expected a number, got {value!r}")
        try:
            return float(value)
        except (TypeError, ValueError):
            raise ConfigError(field, f"expected a number, got {value!r}") from None
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(field, f"expected a string, got {value!r}")
        return value
    return value


def build_options(options_cls: type[OptionsT], raw: Mapping[str, Any] | OptionsT | None, *, owner: str) -> OptionsT:
    """Build ``options_cls`` from ``raw``; ``owner`` names the component in error messages.

    ``raw`` may already be an instance (returned as is once its ``Literal`` fields are checked),
    ``None`` (all defaults) or a mapping.
    """
    if raw is None:
        raw = {}
    if isinstance(raw, options_cls):
        _check_literal_fields(raw, owner)
        return raw
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{owner} options", f"expected a mapping, got {type(raw).__name__}")
    fields = {f.name: f for f in dataclasses.fields(options_cls) if f.init}  # type: ignore[arg-type]
    hints = typing.get_type_hints(options_cls)
    values: dict[str, Any] = {}
    for key, value in raw.items():
        key = key.replace("-", "_")
        if key not in fields:
            raise ConfigError(f"{owner} option {key!r}", "unknown option", sorted(fields))
        values[key] = _convert(value, hints[key], f"{owner} option {key!r}")
    try:
        return options_cls(**values)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{owner} options", str(exc)) from None


def options_as_dict(options: Any) -> dict[str, Any]:
    """A JSON-friendly dict of a dataclass options instance (tuples become lists)."""
    out = {}
    for f in dataclasses.fields(options):
        v = getattr(options, f.name)
        out[f.name] = list(v) if isinstance(v, tuple) else v
    return out
