"""One algorithm's reports over seeds: mean ± standard deviation of each figure, chosen and last checkpoint
(and the imitated start, where every report has one).

    python -m uavsearch.experiments.seeds_table --reports results/x/report_s0 results/x/report_s1 --out results/x/seeds.md

Each report directory is one written by `report_run` (its metrics.json): the same algorithm,
scenario and evader, one seed each. The heuristic's column is the first report's (every report
evaluates it on the same episodes).
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import statistics

import tyro

from uavsearch.provenance import git_commit

FIGURES = [("success %", "success_rate", 100.0), ("collision departure %", "collision_departure_rate", 100.0),
           ("task time s", "task_time_mean", 1.0), ("search time s", "search_time_mean", 1.0),
           ("focused time s", "focused_time_mean", 1.0), ("losses per found episode", "losses_per_found_episode", 1.0),
           ("reward (default reading)", "reward_mean", 1.0), ("reward (paper's reading)", "paper_reward_mean", 1.0)]  # fmt: skip


def _pm(values: list[float], scale: float) -> str:
    """'mean ± sd' over seeds (no sd for one)."""
    m = scale * statistics.fmean(values)
    return f"{m:.1f}" if len(values) < 2 else f"{m:.1f} ± {scale * statistics.stdev(values):.1f}"


def table(reports: list[pathlib.Path]) -> str:
    """The markdown table over the reports' seeds."""
    loaded = [json.loads((r / "metrics.json").read_text()) for r in reports]
    algo = next(k for k in loaded[0]["results"] if k != "heuristic" and " (" not in k)
    names = [algo, f"{algo} (last)"] + ([f"{algo} (start)"] if all(f"{algo} (start)" in d["results"] for d in loaded) else [])
    heads = [f"{algo}, chosen checkpoint", f"{algo}, last checkpoint", f"{algo}, imitated start"][: len(names)]
    lines = [f"| figure | {' | '.join(heads)} | heuristic |", "|---" * (len(heads) + 2) + "|"]
    for label, key, scale in FIGURES:
        cols = []
        for name in names:
            values = [d["results"][name].get(key) for d in loaded]
            cols.append("n/a" if None in values else _pm(values, scale))
        h = loaded[0]["results"]["heuristic"].get(key)
        lines.append(f"| {label} | {' | '.join(cols)} | {'n/a' if h is None else f'{scale * h:.1f}'} |")
    seeds = ", ".join(str(json.loads((r / "config.json").read_text())["seed"]) for r in reports)
    lines += ["", f"Mean ± standard deviation over seeds {seeds}, {loaded[0]['meta']['eval_episodes']} episodes each; "
              f"from {', '.join(map(str, reports))}; written by `python -m uavsearch.experiments.seeds_table --reports "
              f"{' '.join(map(str, reports))}` at {git_commit()}."]  # fmt: skip
    return "\n".join(lines) + "\n"


@dataclasses.dataclass(frozen=True)
class Args:
    """A table over seeds from report directories."""

    reports: tuple[str, ...]
    """report directories written by report_run, one seed each"""
    out: str
    """the markdown file to write"""


def main(argv=None) -> None:
    """Write (and print) the table."""
    a = tyro.cli(Args, args=argv, prog="python -m uavsearch.experiments.seeds_table")
    text = table([pathlib.Path(r) for r in a.reports])
    pathlib.Path(a.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
