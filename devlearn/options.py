"""Strict, typed options for every registered component.

Each optimizer, schedule and oracle declares its options as a frozen dataclass (its ``Options``
attribute). :func:`build_options` turns a mapping -- from Python, a TOML campaign file or the CLI's
``key=value`` strings -- into that dataclass: an unknown key is an error listing the accepted ones
(never ``kwargs.get`` swallowing a typo), a value is converted to the field's declared type, and the
dataclass's ``__post_init__`` validates what concerns several fields.

A field's own range is declared on it, ``Annotated[float, Range(gt=0)]``, and checked here, like a
``Literal`` field's choices: one rule, one message form (``must be finite and > 0, got -1.0``),
instead of a hand-written check per field.

A ``Literal`` field's choices are checked here and nowhere else, on both ways in: a mapping's
values as they are converted, and an options instance handed to a component as it is (the
dataclasses' ``__post_init__`` does not repeat the check, so constructing one directly with a
bad choice fails where a component receives it).
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Annotated, Any, Literal, TypeVar, get_args, get_origin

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


@dataclass(frozen=True)
class Range:
    """An option's range, declared on its field as ``Annotated[float, Range(ge=0)]`` and checked by
    :func:`build_options` (both bounds optional; ``finite``: inf and NaN are refused, the default,
    since a value that overflows a rollout is no setting; ``note`` says what the value means, in
    the message). On a tuple of numbers it applies to each item; ``None`` passes an optional field."""

    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    finite: bool = True
    note: str = ""

    def describe(self, integer: bool = False) -> str:
        """The rule in words: ``finite and > 0``, ``in [0, 1]``, ``>= 0 (inf: never)`` (an integer's
        without ``finite``)."""
        lo, hi = (self.ge if self.ge is not None else self.gt), (self.le if self.le is not None else self.lt)
        low = None if lo is None else f"{'[' if self.ge is not None else '('}{_num(lo)}"
        up = None if hi is None else f"{_num(hi)}{']' if self.le is not None else ')'}"
        if low is not None and up is not None:
            words = f"in {low}, {up}"
        else:
            words = " and ".join(w for w in (
                f"> {_num(self.gt)}" if self.gt is not None else "", f">= {_num(self.ge)}" if self.ge is not None else "",
                f"< {_num(self.lt)}" if self.lt is not None else "", f"<= {_num(self.le)}" if self.le is not None else "")
                if w)
        if self.finite and not integer and (low is None or up is None):
            words = f"finite and {words}" if words else "finite"
        return f"{words} ({self.note})" if self.note else words

    def violated_by(self, value: Any) -> bool:
        """True when number ``value`` breaks the range (NaN breaks every range)."""
        v = float(value)
        if math.isnan(v) or (self.finite and not math.isfinite(v)):
            return True
        return ((self.gt is not None and not v > self.gt) or (self.ge is not None and not v >= self.ge)
                or (self.lt is not None and not v < self.lt) or (self.le is not None and not v <= self.le))


def _num(x: float) -> str:
    return f"{x:g}"


def _range_of(tp: Any) -> tuple[Range | None, bool, bool]:
    """The :class:`Range` declared in annotation ``tp`` (through ``| None`` and tuples), whether it
    applies to a tuple's items, and whether the number is an integer."""
    if get_origin(tp) is Annotated:
        rule = next((m for m in tp.__metadata__ if isinstance(m, Range)), None)
        base = get_args(tp)[0]
        if rule is not None and base not in (int, float):  # a declaration's mistake, not the user's
            raise TypeError(f"Range declares a number's range, not {base!r}'s: put it on the items, "
                            "tuple[Annotated[float, Range(...)], ...]")
        return rule, False, base is int
    if get_origin(tp) in (typing.Union, types.UnionType):
        for arg in get_args(tp):
            found = _range_of(arg)
            if found[0] is not None:
                return found
    if get_origin(tp) in (tuple, list):
        args = [a for a in get_args(tp) if a is not Ellipsis]
        if args:
            rule, _, integer = _range_of(args[0])
            return rule, rule is not None, integer
    return None, False, False


def check_ranges(options: Any, owner: str) -> None:
    """Each field of ``options`` declared with a :class:`Range` lies in it; else one
    :class:`ConfigError` naming the option, its rule and the value."""
    hints = typing.get_type_hints(type(options), include_extras=True)
    for f in dataclasses.fields(options):
        _check_range(getattr(options, f.name), hints.get(f.name), f"{owner} option {f.name!r}")


def _check_range(value: Any, tp: Any, field: str) -> None:
    rule, items, integer = _range_of(tp)
    if rule is None or value is None:
        return
    for v in (value if items else (value,)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or rule.violated_by(v):
            raise ConfigError(field, f"must be {rule.describe(integer)}, got {value!r}")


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
    if origin in (dict, Mapping) or tp is dict:
        return _mapping(value, field)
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


def _mapping(value: Any, field: str) -> dict:
    """A mapping-valued option: a mapping as it is, or the command line's text of a TOML inline table
    (``{n_basis = 3, goal = "learned"}``), which is how a campaign file writes it too."""
    if isinstance(value, Mapping):
        return dict(value)
    how = 'a TOML inline table, e.g. {n_basis = 3, goal = "learned"} (quote it in the shell)'
    if not isinstance(value, str):
        raise ConfigError(field, f"expected a table, got {value!r}", how)
    import tomllib

    try:
        parsed = tomllib.loads(f"value = {value}")["value"]
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(field, f"{value!r} is not a TOML inline table ({exc})", how) from None
    if not isinstance(parsed, dict):
        raise ConfigError(field, f"expected a table, got {value!r}", how)
    return parsed


def build_options(options_cls: type[OptionsT], raw: Mapping[str, Any] | OptionsT | None, *, owner: str) -> OptionsT:
    """Build ``options_cls`` from ``raw``; ``owner`` names the component in error messages.

    ``raw`` may already be an instance (returned as is once its ``Literal`` fields are checked),
    ``None`` (all defaults) or a mapping.
    """
    if raw is None:
        raw = {}
    if isinstance(raw, options_cls):
        _check_literal_fields(raw, owner)
        check_ranges(raw, owner)
        return raw
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{owner} options", f"expected a mapping, got {type(raw).__name__}")
    fields = {f.name: f for f in dataclasses.fields(options_cls) if f.init}  # type: ignore[arg-type]
    hints = typing.get_type_hints(options_cls)
    declared = typing.get_type_hints(options_cls, include_extras=True)
    values: dict[str, Any] = {}
    for key, value in raw.items():
        key = key.replace("-", "_")
        if key not in fields:
            raise ConfigError(f"{owner} option {key!r}", "unknown option", sorted(fields))
        values[key] = _convert(value, hints[key], f"{owner} option {key!r}")
        _check_range(values[key], declared[key], f"{owner} option {key!r}")  # before the cross-field checks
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


# -- options composed of parts ---------------------------------------------------------------------
_COMPOSED: dict[tuple, type] = {}


def compose_options(name: str, parts: Sequence[type], defaults: Mapping[str, Any] | None = None) -> type:
    """One flat, frozen options class holding every field of ``parts`` (frozen dataclasses), in order.

    A component made of pieces -- a MuJoCo oracle's rollout, its task, a robot's attachments --
    keeps one flat set of ``key=value`` options (what a campaign file or ``--oracle-opt`` names)
    while each piece owns and checks its own: building the composed class builds every part, so
    each part's ``__post_init__`` validates its fields, and :meth:`part` returns a part's instance.
    ``defaults`` replace some fields' defaults (a robot's own calibration). Two parts declaring
    the same field is a programming error, raised here. The class is cached per (name, parts,
    defaults) and pickles by its recipe, so it need not live in a module."""
    defaults = dict(defaults or {})
    recipe = tuple(sorted(defaults.items()))
    key = (name, tuple(parts), tuple((k, repr(v)) for k, v in recipe))
    cls = _COMPOSED.get(key)
    if cls is not None:
        return cls
    specs: list[tuple[str, Any, Any]] = []
    owner_of: dict[str, type] = {}
    for piece in parts:
        hints = typing.get_type_hints(piece, include_extras=True)  # each part's ranges stay declared
        for f in dataclasses.fields(piece):
            if f.name in owner_of:
                raise TypeError(f"option {f.name!r} is declared by {owner_of[f.name].__name__} and {piece.__name__}")
            owner_of[f.name] = piece
            if f.name in defaults:
                spec = dataclasses.field(default=defaults.pop(f.name))
            elif f.default_factory is not dataclasses.MISSING:  # a mutable default (a table), fresh per instance
                spec = dataclasses.field(default_factory=f.default_factory)
            else:
                spec = dataclasses.field(default=f.default)
            specs.append((f.name, hints[f.name], spec))
    if defaults:
        raise TypeError(f"defaults for options no part declares: {sorted(defaults)}")
    field_parts = {p: tuple(f.name for f in dataclasses.fields(p)) for p in parts}

    def __post_init__(self: Any) -> None:
        built = {p: p(**{n: getattr(self, n) for n in names}) for p, names in field_parts.items()}
        object.__setattr__(self, "_parts", built)

    def part(self: Any, part_cls: type[OptionsT]) -> OptionsT:
        """The instance of the part ``part_cls`` these options hold (checked when they were built)."""
        return self._parts[part_cls]

    def __reduce__(self: Any) -> tuple:
        return _rebuild, (name, tuple(parts), recipe, options_as_dict(self))

    cls = dataclasses.make_dataclass(
        name, specs, frozen=True,
        namespace={"__post_init__": __post_init__, "part": part, "__reduce__": __reduce__,
                   "parts": tuple(parts), "__doc__": f"{name}: the options of {', '.join(p.__name__ for p in parts)}."})
    _COMPOSED[key] = cls
    return cls


def _rebuild(name: str, parts: tuple[type, ...], defaults: tuple[tuple[str, Any], ...], values: dict[str, Any]) -> Any:
    """Unpickle composed options: rebuild the class from its recipe, then the instance."""
    cls = compose_options(name, parts, dict(defaults))
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})
