"""Learning curves of several runs on one figure, and a table of their evaluations so far.

    python -m uavsearch.experiments.compare_runs --runs paper=runs/a difference=runs/b --out results/x

Writes curves.png and table.md (per run: the last step reached, the mean eval success over the
steps every run reached, the best eval success and its step) plus each run's config.json and
metrics.jsonl, so that the figure can be redrawn from what is committed.
"""

from __future__ import annotations

import dataclasses
import pathlib

import tyro

from uavsearch.algorithms.common.logger import copy_record, read
from uavsearch.plotting.curves import learning_curves
from uavsearch.provenance import git_commit


def compare(runs: dict[str, pathlib.Path], out: pathlib.Path) -> str:
    """Write the figure, the table and the copies; return the table."""
    records = {name: [r for r in read(path) if r.get("eval/success_rate") is not None] for name, path in runs.items()}
    common = min(max(r["step"] for r in recs) for recs in records.values())
    lines = ["| run | steps reached | mean eval success to step %d | best eval success (step) |" % common, "|---|---|---|---|"]
    for name, recs in records.items():
        early = [r["eval/success_rate"] for r in recs if r["step"] <= common]
        best = max(recs, key=lambda r: r["eval/success_rate"])
        lines.append(f"| {name} | {recs[-1]['step']} | {100 * sum(early) / len(early):.1f}% | "
                     f"{100 * best['eval/success_rate']:.0f}% ({best['step']}) |")  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    learning_curves({n: recs for n, recs in records.items()}, out / "curves.png", "evaluation on 50 episodes")
    for name, path in runs.items():
        copy_record(path, out / name)
    table = "\n".join(lines) + "\n"
    cmd = "python -m uavsearch.experiments.compare_runs --runs " + " ".join(f"{n}={p}" for n, p in runs.items())
    (out / "table.md").write_text(table + f"\nEach evaluation: 50 episodes. `{cmd} --out {out}` at {git_commit()}.\n")
    return table


@dataclasses.dataclass(frozen=True)
class Args:
    """Compare training runs' curves and final evaluations."""

    runs: tuple[str, ...]
    """NAME=RUN_DIR items"""
    out: str
    """where the comparison goes"""


def main(argv=None) -> str:
    """Parse NAME=RUN_DIR pairs and compare."""
    a = tyro.cli(Args, args=argv, prog="python -m uavsearch.experiments.compare_runs")
    runs = {}
    for item in a.runs:
        name, sep, path = item.partition("=")
        if not sep or not (pathlib.Path(path) / "metrics.jsonl").exists():
            raise SystemExit(f"error: runs item {item!r} must be NAME=RUN_DIR with a metrics.jsonl")
        runs[name] = pathlib.Path(path)
    table = compare(runs, pathlib.Path(a.out))
    print(table)
    return table


if __name__ == "__main__":
    main()
