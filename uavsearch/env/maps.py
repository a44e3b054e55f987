"""Custom maps from YAML or JSON files, validated key by key.

A map file is a mapping whose keys are EnvParams fields, plus `base` (a scenario name to start
from, default S0). Example::

    base: S0
    starts: [[80, 80], [80, 100], [100, 80]]
    obstacles:            # (xmin, ymin, xmax, ymax) in metres
      - [215, 215, 285, 285]
    evader: random

Every error names the offending key and value.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import typing

import yaml

from uavsearch.env.fieldcheck import coerce
from uavsearch.env.params import EnvParams, validate
from uavsearch.env.scenarios import SCENARIOS

_FIELDS = {f.name: f for f in dataclasses.fields(EnvParams)}


def parse_map(data) -> EnvParams:
    """Turn a decoded map mapping into validated EnvParams: each key read as its field's declared type
    (`fieldcheck.coerce`), then the whole checked (`params.validate`)."""
    if not isinstance(data, dict):
        raise ValueError(f"the map must be a mapping of keys, got {data!r}")
    data = dict(data)
    base = data.pop("base", "S0")
    if base not in SCENARIOS:
        raise ValueError(f"base={base!r} is unknown; valid: {', '.join(SCENARIOS)}")
    hints = typing.get_type_hints(EnvParams, include_extras=True)
    changes = {}
    for key, value in data.items():
        if key not in _FIELDS:
            raise ValueError(f"{key}={value!r} is an unknown key; valid: base, {', '.join(_FIELDS)}")
        changes[key] = coerce(key, value, hints[key])
    params = dataclasses.replace(SCENARIOS[base]("evasive"), **changes)
    if "obstacles" in changes and "random_obstacles" not in changes:
        params = dataclasses.replace(params, random_obstacles=None)
    return validate(params)


class _UniqueKeyLoader(yaml.SafeLoader):
    """YAML's safe loader, refusing a key given twice in one mapping (PyYAML keeps the last silently)."""

    def construct_mapping(self, node, deep=False):
        """The mapping, or a ConstructorError at the repeated key naming where it was first given."""
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key {key!r} is given twice (first on line {seen[key] + 1})", key_node.start_mark)
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


def _unique_pairs(pairs):
    """A JSON object as a dict, refusing a key given twice."""
    out = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"key {k!r} is given twice")
        out[k] = v
    return out


def _yaml_where(e: yaml.YAMLError) -> str:
    """'line L, column C: problem (context at line L', column C')' of a YAML error, 1-based."""
    mark, context = getattr(e, "problem_mark", None), getattr(e, "context_mark", None)
    where = f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "position unknown"
    reason = getattr(e, "problem", None) or str(e).splitlines()[0]
    if context is not None and getattr(e, "context", None) and (mark is None or context.line != mark.line):
        reason += f" ({e.context} at line {context.line + 1}, column {context.column + 1})"
    return f"{where}: {reason}"


def _read(path: pathlib.Path):
    """The decoded mapping of a YAML or JSON file (ValueError naming the file, line and problem)."""
    text = path.read_text()
    try:
        if path.suffix == ".json":
            return json.loads(text, object_pairs_hook=_unique_pairs)
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (a SafeLoader subclass)
    except json.JSONDecodeError as e:
        raise ValueError(f"map file={str(path)!r}: line {e.lineno}, column {e.colno}: {e.msg}") from None
    except yaml.YAMLError as e:
        raise ValueError(f"map file={str(path)!r}: {_yaml_where(e)}") from None
    except ValueError as e:  # a repeated JSON key
        raise ValueError(f"map file={str(path)!r}: {e}") from None


MAP_SUFFIXES = (".yaml", ".yml", ".json")


def is_map_file(scenario: str | pathlib.Path) -> bool:
    """Whether a scenario argument names a map file (by its suffix) rather than a preset."""
    return str(scenario).endswith(MAP_SUFFIXES)


def map_keys(scenario: str | pathlib.Path) -> list[str]:
    """The keys a map file sets, read as `load_map` reads it ([] for a preset's name)."""
    if not is_map_file(scenario):
        return []
    data = _read(pathlib.Path(scenario))
    return [k for k in data if k != "base"] if isinstance(data, dict) else []


def load_map(path: str | pathlib.Path) -> EnvParams:
    """Read a YAML or JSON map file into validated EnvParams; every error names the file."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise ValueError(f"map file={str(path)!r} does not exist")
    data = _read(path)
    try:
        return parse_map(data)
    except ValueError as e:
        raise ValueError(f"map file={str(path)!r}: {e}") from None
