"""Table 3 from committed run reports: each algorithm's 1000-episode evaluation beside the paper's, and the heuristic.

    python -m uavsearch.experiments.table3 --reports results/ngasac_s0_evasive results/mappo_s0_evasive \\
        results/maddpg_s0_evasive --out results/table3_s0_evasive.md

Reads each report's metrics.json (written by `report_run`; nothing is re-evaluated) and writes one
markdown table: for every algorithm "ours" and "paper" columns, then the heuristic (from the first report).
"""

from __future__ import annotations

import dataclasses
import json
import pathlib

import tyro

from uavsearch.experiments.report_run import ROWS, _cell, paper_cell, row_label
from uavsearch.provenance import git_commit


def table(reports: list[pathlib.Path]) -> str:
    """The markdown table and its provenance lines."""
    loaded = [json.loads((r / "metrics.json").read_text()) for r in reports]
    algos = [next(k for k in d["results"] if k != "heuristic" and not k.endswith(" (last)")) for d in loaded]
    head = " | ".join(f"{a} (ours) | {a} (paper)" for a in algos)
    lines = [f"| metric | {head} | heuristic (ours) |", "|---|" + "---|" * (2 * len(algos) + 1)]
    for name, mk, sk, scale in ROWS:
        cells = [f"{_cell(d['results'][a], mk, sk, scale)} | {paper_cell(d['paper'], name)}" for a, d in zip(algos, loaded)]
        lines.append(f"| {row_label(name, scale)} | {' | '.join(cells)} | {_cell(loaded[0]['results']['heuristic'], mk, sk, scale)} |")
    lines.append("")
    for a, d, r in zip(algos, loaded, reports):
        m = d["meta"]
        step = m["selection"]["step"] if "selection" in m else m["best_checkpoint_step"]  # reports before the selection
        lines.append(f"- {a}: `{r}`, reported checkpoint step {step} of {m['train_steps']}, "
                     f"{m['eval_episodes']} episodes (seed {m['eval_seed']}), trained at {', '.join(m['train_commits'] or [])}, "
                     f"{m['train_wall_clock_s'] / 60:.0f} min on {m['train_machine']}; train: `{m['train_command']}`")  # fmt: skip
    lines.append(f"\nWritten by `python -m uavsearch.experiments.table3 --reports {' '.join(map(str, reports))}` at {git_commit()}.")
    return "\n".join(lines) + "\n"


@dataclasses.dataclass(frozen=True)
class Args:
    """Table 3 from report directories."""

    reports: tuple[str, ...]
    """report directories written by report_run"""
    out: str
    """the markdown file to write"""


def main(argv=None) -> str:
    """Write (and print) the table."""
    a = tyro.cli(Args, args=argv, prog="python -m uavsearch.experiments.table3")
    reports = [pathlib.Path(r) for r in a.reports]
    for r in reports:
        if not (r / "metrics.json").exists():
            raise SystemExit(f"error: reports item {str(r)!r} holds no metrics.json (write it with report_run)")
    text = table(reports)
    pathlib.Path(a.out).write_text(text)
    print(text)
    return text


if __name__ == "__main__":
    main()
