"""Each dataclass field declares the values it accepts once, in its type; one function reads values into
those types, one checks them.

A numeric field's type may carry a `Range` (`Annotated[float, Range(gt=0)]`, or an alias below):
every float must be finite, every int a real integer, and both inside their range. Literal fields
take one of their choices, bool fields true or false. `coerce` turns a decoded value (a map file's,
or a command line's through `from_text`) into the declared type, nested tuples and dataclasses
included; `field_errors` checks a whole dataclass against the declarations. Both read the type
hints, so a new field is read and checked as soon as it is declared.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Annotated, Literal


@dataclasses.dataclass(frozen=True)
class Range:
    """Bounds of a numeric field (None: unbounded on that side)."""

    gt: float | None = None
    ge: float | None = None
    le: float | None = None
    lt: float | None = None

    def describe(self) -> str:
        """'> 0', '>= 1 and <= 16', ... (empty when unbounded)."""
        parts = [f"{op} {b:g}" for op, b in ((">", self.gt), (">=", self.ge), ("<=", self.le), ("<", self.lt))
                 if b is not None]  # fmt: skip
        return " and ".join(parts)

    def holds(self, v: float) -> bool:
        """Whether v lies inside the bounds."""
        return ((self.gt is None or v > self.gt) and (self.ge is None or v >= self.ge)
                and (self.le is None or v <= self.le) and (self.lt is None or v < self.lt))  # fmt: skip


Positive = Annotated[float, Range(gt=0)]
NonNegative = Annotated[float, Range(ge=0)]
Count = Annotated[int, Range(ge=1)]  # a count of things or steps: at least one
NonNegativeCount = Annotated[int, Range(ge=0)]


def split_hint(hint):
    """(the hint without None, whether None is allowed, its Range or None)."""
    optional = False
    if typing.get_origin(hint) in (typing.Union, types.UnionType) and type(None) in typing.get_args(hint):
        rest = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(rest) == 1:
            hint, optional = rest[0], True
    bound = None
    if typing.get_origin(hint) is Annotated:
        hint, *extras = typing.get_args(hint)
        bound = next((x for x in extras if isinstance(x, Range)), None)
    return hint, optional, bound


def value_error(name: str, value, hint) -> str | None:
    """Why `value` is not a value of the declared type `hint` of field `name` ('name=value must ...'), or None."""
    hint, optional, bound = split_hint(hint)
    if value is None:
        return None if optional else f"{name}=None must be set"
    if typing.get_origin(hint) is Literal:
        choices = typing.get_args(hint)
        return None if value in choices else f"{name}={value!r} must be one of {', '.join(map(repr, choices))}"
    if hint is bool:
        return None if isinstance(value, bool) else f"{name}={value!r} must be true or false"
    if hint in (int, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f"{name}={value!r} must be a number"
        if hint is int and not isinstance(value, int):
            return f"{name}={value!r} must be an integer"
        if not math.isfinite(value):
            return f"{name}={value!r} must be a finite number"
        if bound is not None and not bound.holds(value):
            return f"{name}={value!r} must be {bound.describe()}"
    return None


def _describe(hint) -> str:
    """How an error names what a value of `hint` looks like: 'number', '4-number list', 'text', ..."""
    hint = split_hint(hint)[0]
    args = typing.get_args(hint)
    if hint in (int, float):
        return "number"
    if typing.get_origin(hint) is tuple and args and args[-1] is not Ellipsis:
        return f"{len(args)}-number list" if all(split_hint(a)[0] in (int, float) for a in args) else f"{len(args)}-item list"
    return "text" if hint is str else "value"


def coerce(name: str, value, hint):
    """`value` (as YAML or JSON decoded it) as the declared type `hint` of field `name`, or a ValueError
    'name=value must ...'. Ranges are `field_errors`'s; a number YAML 1.1 left as text (1e30) counts."""
    hint, optional, _ = split_hint(hint)
    if value is None and optional:
        return None
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is Literal:
        if value not in args:
            raise ValueError(f"{name}={value!r} must be one of {', '.join(map(repr, args))}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ValueError(f"{name}={value!r} must be text")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{name}={value!r} must be true or false")
        return value
    if hint in (int, float):
        kind, given = ("an integer" if hint is int else "a number"), value
        if isinstance(value, str):
            try:
                value = float(value)
            except ValueError:
                raise ValueError(f"{name}={value!r} must be {kind}") from None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{name}={value!r} must be {kind}")
        if hint is int:
            if not float(value).is_integer():
                raise ValueError(f"{name}={given!r} must be an integer")
            return int(value)
        return float(value)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            what = f"{_describe(args[0])}s" if args[-1] is Ellipsis else f"{len(args)} {_describe(args[0])}s"
            raise ValueError(f"{name}={value!r} must be a list of {what}")
        if args[-1] is Ellipsis:
            return tuple(coerce(f"{name}[{i}]", v, args[0]) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ValueError(f"{name}={value!r} must be a list of {len(args)} {_describe(args[0])}s")
        return tuple(coerce(f"{name}[{i}]", v, a) for i, (v, a) in enumerate(zip(value, args)))
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            raise ValueError(f"{name}={value!r} must be a mapping of {hint.__name__} fields")
        hints = typing.get_type_hints(hint, include_extras=True)
        fields = [f.name for f in dataclasses.fields(hint)]
        for k, v in value.items():
            if k not in fields:
                raise ValueError(f"{name}.{k}={v!r} is an unknown key; valid: {', '.join(fields)}")
        return hint(**{k: coerce(f"{name}.{k}", v, hints[k]) for k, v in value.items()})
    return value


_TRUE, _FALSE = ("true", "yes", "on", "1"), ("false", "no", "off", "0")


def from_text(name: str, text: str, hint):
    """A command line's `text` as the declared type `hint` of field `name`: choices and text as typed, true/false
    words, numbers; none/null where None is allowed; anything else (points, rectangles, a nested block) as YAML."""
    bare, optional, _ = split_hint(hint)
    if optional and text.lower() in ("none", "null"):
        return None
    if bare is bool:
        if text.lower() not in _TRUE + _FALSE:
            raise ValueError(f"{name}={text!r} must be true or false")
        return text.lower() in _TRUE
    if typing.get_origin(bare) is Literal or bare in (str, int, float):
        return coerce(name, text, hint)
    import yaml

    return coerce(name, yaml.safe_load(text), hint)


def field_errors(obj, prefix: str = "") -> list[str]:
    """Every field of dataclass `obj` whose value its declared type refuses ('name=value must ...').

    Tuples of numbers (points, rectangles) must hold finite numbers; nested dataclasses are checked
    field by field, their names prefixed ('random_obstacles.count=0 must be >= 1').
    """
    out = []
    hints = typing.get_type_hints(type(obj), include_extras=True)
    for f in dataclasses.fields(obj):
        name, value = prefix + f.name, getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            out += field_errors(value, prefix=f"{name}.")
        elif isinstance(value, tuple):
            out += [f"{name}[{i}]={item!r} must hold finite numbers" for i, item in enumerate(value)
                    if not all(_finite(v) for v in (item if isinstance(item, tuple) else (item,)))]  # fmt: skip
        else:
            error = value_error(name, value, hints[f.name])
            out += [error] if error else []
    return out


def _finite(v) -> bool:
    """A finite real number (not a bool)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
