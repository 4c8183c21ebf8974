"""An option's range is declared on its field (``Annotated[float, Range(...)]``) and checked by
build_options, in one message form: the rule, its bounds, and every registered component's
declared ranges hold their defaults and refuse a value just outside."""

import dataclasses
import math
import typing
from dataclasses import dataclass
from typing import Annotated

import pytest

from devlearn import registry
from devlearn.errors import ConfigError
from devlearn.options import Range, _range_of, build_options
from devlearn.schedules.linear import LinearOptions, LinearSchedule


@dataclass(frozen=True)
class Opts:
    rate: Annotated[float, Range(gt=0)] = 1.0
    pull: Annotated[float, Range(ge=0, le=1, note="1: the full lead")] = 1.0
    when: Annotated[float, Range(ge=0, finite=False, note="inf: never")] = math.inf
    sizes: tuple[Annotated[float, Range(gt=0)], ...] = (1.0,)
    window: Annotated[int, Range(ge=3)] | None = None
    span: Annotated[float, Range(gt=0, lt=1)] = 0.5

    def __post_init__(self) -> None:  # a cross-field rule that a value out of range would break
        if 1.0 / self.rate < 0:
            raise ValueError("unreachable")


@pytest.mark.parametrize("raw, message", [
    ({"rate": 0}, "option 'rate': must be finite and > 0, got 0.0"),
    ({"rate": "inf"}, "option 'rate': must be finite and > 0, got inf"),
    ({"rate": "nan"}, "option 'rate': must be finite and > 0, got nan"),
    ({"pull": 1.5}, "option 'pull': must be in [0, 1] (1: the full lead), got 1.5"),
    ({"when": -1}, "option 'when': must be >= 0 (inf: never), got -1.0"),
    ({"when": "nan"}, "option 'when': must be >= 0 (inf: never), got nan"),
    ({"sizes": "1,-2"}, "option 'sizes': must be finite and > 0, got (1.0, -2.0)"),
    ({"window": 2}, "option 'window': must be >= 3, got 2"),
    ({"span": 1}, "option 'span': must be in (0, 1), got 1.0"),
])
def test_a_value_out_of_its_range_is_one_line_naming_the_option(raw, message):
    with pytest.raises(ConfigError) as err:
        build_options(Opts, raw, owner="thing")
    assert str(err.value) == f"thing {message}"


def test_values_in_range_and_none_pass():
    o = build_options(Opts, {"rate": "2", "when": "inf", "window": "none", "sizes": "0.5,3", "pull": 0}, owner="thing")
    assert (o.rate, o.when, o.window, o.sizes, o.pull) == (2.0, math.inf, None, (0.5, 3.0), 0.0)


def test_an_instance_handed_to_a_component_is_checked_as_a_mapping_is():
    with pytest.raises(ConfigError, match=r"^schedule 'linear' option 'rate': must be finite and >= 0, got -1$"):
        LinearSchedule(LinearOptions(rate=-1))


def _outside(rule: Range, integer: bool) -> object:
    """A value just outside ``rule``."""
    if rule.gt is not None:
        return rule.gt
    if rule.ge is not None:
        return rule.ge - 1
    if rule.lt is not None:
        return rule.lt
    if rule.le is not None:
        return rule.le + 1
    return math.inf


def _declared_options():
    for reg in (registry.schedules, registry.curricula, registry.oracles, registry.optimizers, registry.primitives,
                registry.tasks):
        for name in reg.names():
            try:
                cls = getattr(reg.get(name), "Options", None)
            except Exception:  # noqa: BLE001 - a component whose extra is not installed (pgpe without torch)
                continue
            if isinstance(cls, type) and dataclasses.is_dataclass(cls):
                hints = typing.get_type_hints(cls, include_extras=True)
                ranged = [(f.name, *_range_of(hints[f.name])) for f in dataclasses.fields(cls)]
                if any(r is not None for _, r, _, _ in ranged):
                    yield pytest.param(cls, [(n, r, items, integer) for n, r, items, integer in ranged if r is not None],
                                       id=f"{reg.kind}:{name}")


@pytest.mark.parametrize("cls, ranged", list(_declared_options()))
def test_every_declared_range_holds_its_default_and_refuses_a_value_outside(cls, ranged):
    defaults = build_options(cls, {}, owner="c")
    for name, rule, items, integer in ranged:
        value = getattr(defaults, name)
        assert value is None or not any(rule.violated_by(v) for v in (value if items else (value,))), name
        bad = _outside(rule, integer)
        if integer and isinstance(bad, float) and not math.isfinite(bad):
            continue  # an integer cannot be infinite
        with pytest.raises(ConfigError, match=f"option '{name}': must be"):
            build_options(cls, {name: [bad] if items else bad}, owner="c")


def test_the_converted_components_declare_their_ranges():
    # the schedules, curricula and the noise, synthetic and function oracles declare every range
    ids = {p.id for p in _declared_options()}
    assert {"schedule:linear", "schedule:gradient", "schedule:competence-progress", "schedule:fixed",
            "oracle:synthetic", "oracle:function", "curriculum:trolley-withdrawal", "curriculum:trolley-fading"} <= ids


def test_a_range_on_a_tuple_is_a_declaration_mistake():
    @dataclass(frozen=True)
    class Wrong:
        lengths: Annotated[tuple[float, ...], Range(gt=0)] | None = None

    with pytest.raises(TypeError, match="put it on the items"):
        build_options(Wrong, {"lengths": "1,2"}, owner="w")
