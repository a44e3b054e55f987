"""`uavsearch train`: one option list for every registered algorithm, so `--help` shows them all.

The options are the union of the algorithms' config fields (with their field docstrings as help)
plus the run's own (seed, run dir, progress, TensorBoard). An option that only some algorithms
have says which; one whose default differs between algorithms shows each default and, when not
given, takes the chosen algorithm's. Giving an option the chosen algorithm does not have is an
error naming both.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import textwrap
import typing
from typing import Annotated

import tyro

_UNSET = None  # the merged default of an option whose default differs between algorithms


def field_docs(cls: type) -> dict[str, str]:
    """The docstring under each dataclass field of cls and its bases (the convention tyro reads)."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not dataclasses.is_dataclass(klass):
            continue
        body = ast.parse(textwrap.dedent(inspect.getsource(klass))).body[0].body
        for a, b in zip(body, body[1:]):
            if isinstance(a, ast.AnnAssign) and isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant):
                docs[a.target.id] = str(b.value.value)
    return docs


@dataclasses.dataclass(frozen=True)
class RunArgs:
    """What a training run needs besides its config."""

    seed: int = 0
    """PRNG seed"""
    run_dir: str = "runs/train"
    """where config.json, metrics.jsonl, tb/ and checkpoints/ go; an unfinished run there resumes"""
    progress: bool = True
    """draw a progress bar"""
    tensorboard: bool = True
    """also write TensorBoard scalars (JSONL is always written)"""
    start_from: str | None = None
    """only when the run's checkpoints/last is damaged: go on from this intact checkpoint (best, start or step_N) at its step, critics, optimisers and replay anew"""
    num_seeds: int = 1
    """train this many seeds (seed, seed + 1, ...) in one vmapped program, each into RUN_DIR/seed_S; a seed's numbers differ from its solo run's by rounding (docs/training.md)"""


OPTION_NAMES = {"start_from": "from"}  # RunArgs fields whose option is not their name (`from` is a Python keyword)


def _merged_fields(configs: dict[str, type]) -> dict[str, dict]:
    """name -> {type, default, help, algos}: every config field, in first-seen order."""
    merged: dict[str, dict] = {}
    for algo, cls in configs.items():
        hints, docs = typing.get_type_hints(cls), field_docs(cls)
        for f in dataclasses.fields(cls):
            entry = merged.setdefault(f.name, {"type": hints[f.name], "help": docs.get(f.name, ""), "defaults": {}})
            entry["defaults"][algo] = f.default
    return merged


def _shared_default(entry: dict):
    """The default every algorithm with this option agrees on, or _UNSET where they differ."""
    values = list(entry["defaults"].values())
    return values[0] if all(v == values[0] for v in values) else _UNSET


def train_args_class(configs: dict[str, type]) -> type:
    """The `train` arguments: `--algo`, every algorithm's options, then the run's own."""
    names = tuple(configs)
    specs = [("algo", Annotated[str, tyro.conf.arg(help=f"algorithm: {' | '.join(names)}")],
              dataclasses.field(default=names[0]))]  # fmt: skip
    for name, e in _merged_fields(configs).items():
        if name == "algo":
            continue
        defaults, default = e["defaults"], _shared_default(e)
        same = len({repr(v) for v in defaults.values()}) == 1
        notes = []
        if len(defaults) < len(configs):
            notes.append("only " + ", ".join(defaults))
        if not same:
            by_value: dict = {}
            for a, v in defaults.items():
                by_value.setdefault(repr(v), []).append(a)
            notes.append("None = the algorithm's default: " + "; ".join(f"{v} for {', '.join(a)}" for v, a in by_value.items()))
        text = e["help"] + (f" ({'; '.join(notes)})" if notes else "")
        kind = e["type"] if same else e["type"] | None
        specs.append((name, Annotated[kind, tyro.conf.arg(help=text)], dataclasses.field(default=default)))
    docs, hints = field_docs(RunArgs), typing.get_type_hints(RunArgs)
    for f in dataclasses.fields(RunArgs):
        arg = tyro.conf.arg(help=docs[f.name], name=OPTION_NAMES.get(f.name))
        specs.append((f.name, Annotated[hints[f.name], arg], dataclasses.field(default=f.default)))
    cls = dataclasses.make_dataclass("TrainArgs", specs, frozen=True)
    cls.__doc__ = "Train (or resume) a run; every Table 2 value is a default and can be overridden."
    return cls


def config_of(args, configs: dict[str, type]):
    """(the chosen algorithm's validated config, RunArgs) from parsed arguments; ValueError names a bad option."""
    if args.algo not in configs:
        raise ValueError(f"--algo={args.algo!r} is unknown; valid: {', '.join(configs)}")
    cls = configs[args.algo]
    own = {f.name for f in dataclasses.fields(cls)}
    merged = _merged_fields(configs)
    chosen = {}
    for name, e in merged.items():
        value, default = getattr(args, name), _shared_default(e)
        if name not in own:
            if value != default:
                raise ValueError(f"--{name.replace('_', '-')}={value!r} applies to {', '.join(e['defaults'])}, "
                                 f"not to {args.algo}")  # fmt: skip
        elif value is not _UNSET or default is not _UNSET:
            chosen[name] = value
    run = RunArgs(**{f.name: getattr(args, f.name) for f in dataclasses.fields(RunArgs)})
    return cls(**chosen).validate(), run
