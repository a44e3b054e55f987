"""Each dataclass field declares the values it accepts once, in its type; one function checks them all.

A numeric field's type may carry a `Range` (`Annotated[float, Range(gt=0)]`, or an alias below):
every float must be finite, every int a real integer, and both inside their range. Literal fields
take one of their choices, bool fields true or false. `field_errors` reads these declarations from the
type hints, so a new field is checked as soon as it is declared.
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
Unit = Annotated[float, Range(ge=0, le=1)]


def _split(hint):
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
    hint, optional, bound = _split(hint)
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
