"""`uavsearch reproduce`: train what a table needs that is missing, evaluate it, write the tables and figures.

    uavsearch reproduce all --out results/paper --runs runs/paper --seeds 3
    uavsearch reproduce table3 --quick --out /tmp/paper --runs /tmp/paper_runs   # the pipeline on a tiny budget
    uavsearch reproduce table5 --seeds-together   # each algorithm's seeds in one vmapped program

Each cell of the plan (`plan.py`) trains in its run directory, which is reused when finished and
resumed when not, then is evaluated into `<out>/raw/<cell>.json` (`cells.py`), reused while it
describes the same finished run. A failed cell is retried once and then reported (its error in
`<out>/plan.json`); the tables are written from whatever raw records exist, with the seed count
of every column, and each table's figures (`figures.py`: Table 3 gives Figures 8-12 and a GIF per
evader, Table 4 Figure 13, Table 5 Figure 14). `figures` plans every cell and writes the figures only.
`<out>/README.md` reports it all (`report.py`).
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import sys
from typing import Literal

import tyro

from uavsearch.experiments.reproduce import plan
from uavsearch.experiments.reproduce.backends import BACKENDS, core_groups, run_groups, run_local, run_ray
from uavsearch.experiments.reproduce.cells import Budget, evaluate_heuristic, kept_elsewhere
from uavsearch.experiments.reproduce.figures import write_figures
from uavsearch.experiments.reproduce.report import write_report
from uavsearch.experiments.reproduce.tables import write_tables
from uavsearch.atomic import write_atomic
from uavsearch.provenance import git_commit

QUICK_EPISODES = {"episodes": 20, "table4_episodes": 4, "select_episodes": 4}


@dataclasses.dataclass(frozen=True)
class Args:
    """Reproduce the paper's tables: train the missing cells, evaluate them, write the tables."""

    which: tyro.conf.Positional[Literal["table3", "table4", "table5", "figures", "all"]] = "all"
    """what to regenerate: one table, the figures, or all of it"""
    out: str = "results/paper"
    """where raw/, the tables (markdown and CSV), figures/, plan.json and the report README.md go"""
    runs: str = "runs/paper"
    """where the cells' run directories go"""
    seeds: int = 3
    """seeds 0..seeds-1 of every cell"""
    algos: tuple[str, ...] = ()
    """only the cells of these algorithms (default: every one the tables need)"""
    cells: tuple[str, ...] = ()
    """only these cells, by name (e.g. ablation2_evasive_s0; default: every one the tables need)"""
    steps: int = Budget.steps
    """environment steps per training on S0"""
    family_steps: int = Budget.family_steps
    """environment steps per training on the family (Table 4's family-trained NGASAC, the paper's critic)"""
    set_family_steps: int = Budget.set_family_steps
    """environment steps per training on the family with the set critic (Table 4's other family block)"""
    episodes: int = Budget.episodes
    """reporting episodes per cell (Tables 3 and 5)"""
    table4_episodes: int = Budget.table4_episodes
    """episodes per scenario in Table 4 (the paper's 100)"""
    select_episodes: int = Budget.select_episodes
    """episodes per candidate checkpoint when choosing a cell's reported one"""
    quick: bool = Budget.quick
    """the whole pipeline on a tiny budget (a test of the plumbing): tiny networks and runs, few episodes"""
    progress: bool = True
    """a progress bar per training (local backend with one job only)"""
    backend: Literal["local", "ray"] = "local"
    """local: the cells here, `jobs` at a time; ray: each cell a Ray task (`pip install 'uavsearch[ray]'`)"""
    jobs: int = 1
    """local backend: how many cells run at once, each in a worker pinned to its share of the cores"""
    address: str | None = None
    """the Ray cluster to submit to (e.g. auto); none: a local Ray instance for this plan"""
    cpus_per_cell: float = 1.0
    """the CPUs each cell's Ray task holds"""
    train: bool = True
    """train the missing cells; --no-train evaluates and tabulates only the finished ones (the rest: "missing")"""
    seeds_together: bool = False
    """local backend: train the cells that differ only by seed in one vmapped program per group (as `train --num-seeds`; a seed's numbers then differ from its solo run's by rounding)"""


def reproduce(which: str, out: pathlib.Path, runs: pathlib.Path, seeds: int, budget: Budget, progress: bool = True,
              algos: tuple[str, ...] = (), backend: str = "local", address: str | None = None,
              cpus_per_cell: float = 1.0, train: bool = True, command: str = "", jobs: int = 1,
              names: tuple[str, ...] = (), seeds_together: bool = False) -> dict:  # fmt: skip
    """Run the plan of `which` (only `algos`' cells if any are named, only the cells called `names` if
    any are; with `seeds_together`, cells that differ only by seed train together first); returns
    {"cells": statuses, "groups": the seed groups' statuses, "tables": {name: markdown}, "figures": {file: source}}."""
    commit = git_commit()  # before this plan writes anything: its outputs may be tracked files of the checkout
    cells = plan.cells("all" if which == "figures" else which, seeds, algos, names)
    wanted = plan.TABLES if which in ("all", "figures") else (which,)
    if backend not in BACKENDS:
        raise ValueError(f"backend={backend!r} is unknown; valid: {', '.join(BACKENDS)}")
    if jobs != 1 and backend != "local":
        raise ValueError(f"jobs={jobs!r} applies to the local backend only (backend={backend!r}: use cpus_per_cell)")
    if seeds_together and backend != "local":
        raise ValueError(f"seeds_together applies to the local backend only (backend={backend!r})")
    core_groups(jobs)  # a bad jobs fails before anything runs
    if backend == "ray":
        out, runs = out.resolve(), runs.resolve()  # a Ray worker's working directory need not be ours
    raw = out / "raw"
    raw.mkdir(parents=True, exist_ok=True)
    in_table4 = {c for c in cells if "table4" in wanted and c.in_table4}
    groups = []
    if seeds_together and train:  # not a cell whose raw records stand for a run on another machine (see run_cell)
        todo = [c for c in cells if kept_elsewhere(c, runs, raw, budget, c in in_table4) is None]
        together = [g for g in plan.seed_groups(todo) if len(g.cells) > 1]
        groups = run_groups([(g, runs, budget, progress and jobs == 1) for g in together], jobs)
    tasks = [(c, runs, raw, budget, c in in_table4, progress and backend == "local" and jobs == 1, train, commit) for c in cells]
    statuses = run_local(tasks, jobs) if backend == "local" else run_ray(tasks, address, cpus_per_cell)
    for evader in sorted({c.eval_evader for c in cells}):
        evaluate_heuristic(evader, raw, budget, commit)
    if "table4" in wanted:
        evaluate_heuristic("evasive", raw, budget, commit, table4=True)
    texts = {} if which == "figures" else write_tables(raw, out, list(wanted))
    figures = write_figures(raw, out, list(wanted))
    summary = {"command": command, "commit": commit, "which": which, "seeds": seeds, "algos": list(algos), "backend": backend, "jobs": jobs, "train": train,
               "seeds_together": seeds_together, "budget": dataclasses.asdict(budget), "groups": groups, "cells": statuses}  # fmt: skip
    write_atomic(out / "plan.json", json.dumps(summary, indent=2) + "\n")
    return {"cells": statuses, "groups": groups, "tables": texts, "figures": figures}


def main(argv=None) -> dict:
    """Parse the arguments and reproduce."""
    a = tyro.cli(Args, args=argv, prog="uavsearch reproduce")
    for name in ("seeds", "steps", "family_steps", "set_family_steps", "episodes", "table4_episodes", "select_episodes"):
        if getattr(a, name) <= 0:
            raise SystemExit(f"error: {name}={getattr(a, name)!r} must be > 0")
    command = "uavsearch reproduce " + " ".join(sys.argv[1:] if argv is None else argv)
    sizes = QUICK_EPISODES if a.quick else {k: getattr(a, k) for k in QUICK_EPISODES}
    budget = Budget(steps=a.steps, family_steps=a.family_steps, set_family_steps=a.set_family_steps, quick=a.quick,
                    **sizes)  # fmt: skip
    try:
        result = reproduce(a.which, pathlib.Path(a.out), pathlib.Path(a.runs), a.seeds, budget, a.progress, a.algos,
                           a.backend, a.address, a.cpus_per_cell, a.train, command, a.jobs, a.cells, a.seeds_together)  # fmt: skip
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None
    write_report(pathlib.Path(a.out))
    for text in result["tables"].values():
        print(text + "\n")
    for s in result["groups"]:
        if s["status"] == "failed":
            print(f"seed group {s['cell']} failed after {s['attempts']} attempts ({s['error']}): "
                  "its cells trained one by one")  # fmt: skip
    failed = [s for s in result["cells"] if s["status"] == "failed"]
    for s in failed:
        print(f"failed: {s['cell']} after {s['attempts']} attempts: {s['error']}")
    missing = [s["cell"] for s in result["cells"] if s["status"] == "missing"]
    if missing:
        print(f"not trained (--no-train), so not in the tables: {', '.join(missing)}")
    if failed:
        raise SystemExit(1)
    return result


if __name__ == "__main__":
    main()
