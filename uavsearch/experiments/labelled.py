"""Policies named LABEL=POLICY on a table's command line, the tables' mean ± sd over a label's policies, and the
provenance every such table writes beside itself (`generalist.py`, `family_breakdown.py`)."""

from __future__ import annotations

import dataclasses
import json
import pathlib
import statistics
import sys

from uavsearch.provenance import stamp


@dataclasses.dataclass(frozen=True)
class LabelledPolicies:
    """What every table of labelled policies takes."""

    policies: tuple[str, ...]
    """LABEL=POLICY each (a run directory with its checkpoint, pretrained:NAME, heuristic); a label given to
    several policies (seeds) gets mean ± sd"""
    out: str
    """directory for metrics.json and table.md"""


def parse(items: tuple[str, ...]) -> list[tuple[str, str]]:
    """[(label, policy)] in the order given; SystemExit naming an item that is not LABEL=POLICY."""
    out = []
    for item in items:
        label, sep, policy = item.partition("=")
        if not sep or not label or not policy:
            raise SystemExit(f"policies={item!r} must be LABEL=POLICY")
        out.append((label, policy))
    return out


def cell(values: list, scale: float) -> str:
    """'mean ± sd' over a label's policies, scaled ('mean' for one policy, 'n/a' where a value is missing)."""
    if any(v is None for v in values):
        return "n/a"
    m = scale * statistics.fmean(values)
    return f"{m:.1f}" if len(values) < 2 else f"{m:.1f} ± {scale * statistics.stdev(values):.1f}"


def write(out: str, module: str, argv: list[str] | None, data: dict, meta: dict, table: str, note: str) -> None:
    """Write metrics.json ({**data, "meta": meta + command}) and table.md (the table, then the note with the
    command, commit, machine and wall-clock of `meta`) under `out`, and print the table."""
    command = " ".join([f"python -m {module}", *(sys.argv[1:] if argv is None else argv)])
    meta = {"command": command, **stamp(), **meta}
    where = pathlib.Path(out)
    where.mkdir(parents=True, exist_ok=True)
    (where / "metrics.json").write_text(json.dumps({**data, "meta": meta}, indent=2) + "\n")
    (where / "table.md").write_text(f"{table}\n{note} Written by `{command}` at {meta['commit']} on {meta['machine']} in {meta['wall_clock_s']} s.\n")
    print((where / "table.md").read_text())
