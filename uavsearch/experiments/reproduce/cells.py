"""Train and evaluate one cell of the plan, and the heuristic beside it; each result is a raw JSON file.

A cell's evaluation follows `report_run`: the run's top candidates are re-evaluated on
`select_episodes` episodes of their own key stream, and the chosen one on `episodes` reporting
episodes (seed 0, the same episodes for every cell and the heuristic), its returns also counted
in the paper's reading. A raw file is reused while it describes the same finished run under the
same evaluation settings; anything else is evaluated again. The chosen checkpoint is kept beside
the raw records (`keep_checkpoint`: out/checkpoints/<cell>, a report directory), so a clean clone of the
reproduction can fly every cell it reports and draw its trajectory figures without the run directories.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import time

from uavsearch.experiments.reproduce.plan import TABLE4_SCENARIOS, Cell, SeedGroup
from uavsearch.algorithms.common.rundir import PolicySpec, RunDir, keep_chosen
from uavsearch.atomic import write_atomic
from uavsearch.provenance import stamp

EVAL_SEED = 0


@dataclasses.dataclass(frozen=True)
class Budget:
    """How much each cell trains and how many episodes evaluate it."""

    steps: int = 500_000
    family_steps: int = 2_000_000
    """training steps of a family cell with the paper's critic (many worlds need more samples than S0's)"""
    set_family_steps: int = 300_000
    """training steps of a family cell with the set critic: in its screen (`results/family_critic_screen/`)
    its training-split evaluations stood at 68-82% from 2e4 to 5e4 steps, and a seed of 3e5 trains in about
    85 minutes on a core, where each paper's-critic cell's 2e6 took 19 h (`raw/ngasac_family_s0.json`)"""
    episodes: int = 1000
    """reporting episodes of each cell and of the heuristic (Tables 3 and 5)"""
    table4_episodes: int = 100
    """episodes per scenario in Table 4 (the paper's 100)"""
    select_episodes: int = 300
    """episodes per candidate checkpoint when choosing the reported one"""
    quick: bool = False
    """the tiny size and budget (`registry.TINY_FIELDS`, `plan.QUICK_BUDGET`) (a test of the pipeline)"""

    def config(self, cell: Cell):
        """The cell's config on this budget."""
        if not cell.family:
            return cell.config(self.steps, self.quick)
        return cell.config(self.set_family_steps if cell.critic == "set" else self.family_steps, self.quick)


def _write(path: pathlib.Path, record: dict) -> dict:
    """Write a raw record atomically and return it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, json.dumps(record, indent=2) + "\n")
    return record


def _fresh(path: pathlib.Path, identity: dict) -> dict | None:
    """The raw record at path if it was made for `identity`, else None."""
    if not path.exists():
        return None
    record = json.loads(path.read_text())
    return record if record.get("identity") == identity else None


def recorded(cell: Cell, raw: pathlib.Path, budget: Budget, table4: bool = False) -> dict | None:
    """The cell's raw record if it was made on this budget (and, with `table4`, its Table 4 record too),
    else None: what a committed reproduction keeps of a cell whose run is on another machine (a fresh
    clone has the raw records, not the run directories)."""
    path = raw / f"{cell.name}.json"
    if not path.exists():
        return None
    record = json.loads(path.read_text())
    identity = record.get("identity", {})
    wanted = {"cell": cell.identity(), "train_steps": budget.config(cell).steps,
              "episodes": budget.episodes, "select_episodes": budget.select_episodes, "quick": budget.quick}
    if any(identity.get(k) != v for k, v in wanted.items()):
        return None
    of_table4 = {"of": identity, "table4_episodes": budget.table4_episodes}
    if table4 and _fresh(raw / f"{cell.name}_table4.json", of_table4) is None:
        return None
    return record


def kept_elsewhere(cell: Cell, runs: pathlib.Path, raw: pathlib.Path, budget: Budget, table4: bool = False) -> dict | None:
    """The cell's raw record when its run is not on this machine and `recorded` keeps it (the cell is then
    done without training), else None."""
    return None if (runs / cell.name).exists() else recorded(cell, raw, budget, table4)


def _both_readings(policy: str, scenario: str, evader: str, episodes: int) -> dict:
    """The metrics of `episodes` episodes (evaluation seed EVAL_SEED), the paper's reading beside."""
    from uavsearch.episodes import evaluate_both_readings

    return evaluate_both_readings(policy, scenario, evader, episodes, EVAL_SEED)[0]


def train_cell(cell: Cell, runs: pathlib.Path, budget: Budget, progress: bool = False) -> dict:
    """Train (or resume, or reuse) the cell's run; returns its last checkpoint's meta."""
    from uavsearch.algorithms.common.runner import train_unless_finished
    from uavsearch.algorithms.registry import TRAINERS

    config = budget.config(cell)
    run_dir = runs / cell.name
    train_unless_finished(TRAINERS[config.algo][1](config), run_dir, cell.seed, progress=progress)  # TensorBoard as `train`
    return RunDir(run_dir).last_meta()


def train_together(group: SeedGroup, runs: pathlib.Path, budget: Budget, progress: bool = False) -> dict:
    """Train the group's unfinished cells in one vmapped program (`runner.train_missing`, as `train
    --num-seeds`), each into its own run directory; finished ones are left as they are. Returns its status."""
    from uavsearch.algorithms.common.runner import train_missing
    from uavsearch.algorithms.registry import TRAINERS

    t0 = time.perf_counter()
    config = budget.config(group.cells[0])
    trainer = TRAINERS[config.algo][1](config)  # one trainer: the cells differ only by seed
    trained = train_missing([(trainer, c.seed, runs / c.name) for c in group.cells], progress=progress)
    return {"cell": group.name, "status": "done", "trained_together": [[d.name for d in g] for g in trained],
            "wall_clock_s": round(time.perf_counter() - t0, 1)}  # fmt: skip


def kept_checkpoint(out: pathlib.Path, record: dict) -> pathlib.Path:
    """Where a cell's chosen checkpoint is kept: out/checkpoints/<its run directory's name, the cell's>."""
    return out / "checkpoints" / PolicySpec.parse(record["selection"]["chosen"]).run.path.name


def keep_checkpoint(record: dict, out: pathlib.Path) -> pathlib.Path | None:
    """Keep a raw record's chosen checkpoint, with its run's config.json, in `kept_checkpoint` (a report
    directory, which `--policy` flies as the run's best: `rundir.keep_chosen`); returns that directory, or
    None when neither the run nor an earlier copy is here."""
    return keep_chosen(record["selection"]["chosen"], kept_checkpoint(out, record))


def _meta(t0: float, commit: str, **fields) -> dict:
    """Where and when a raw record was evaluated; `commit` is the plan's, read before it wrote anything."""
    return {**fields, "eval_commit": commit, "eval_wall_clock_s": round(time.perf_counter() - t0, 1),
            **stamp("eval_")}  # fmt: skip


def evaluate_cell(cell: Cell, runs: pathlib.Path, raw: pathlib.Path, budget: Budget, commit: str) -> dict:
    """The cell's raw record (raw/<name>.json): the checkpoint chosen among its top candidates (on S0, or a
    family cell's on fresh worlds of its training split), on S0 against its `eval_evader`."""
    from uavsearch.algorithms.common.logger import read
    from uavsearch.episodes import select_checkpoint

    run_dir = runs / cell.name
    last = RunDir(run_dir).last_meta()
    if not last.get("finished"):
        raise RuntimeError(f"run {run_dir} is not finished (step {last['step']}); train it first")
    identity = {"cell": cell.identity(), "train_steps": last["step"], "train_commits": last.get("commits"),
                "episodes": budget.episodes, "select_episodes": budget.select_episodes, "quick": budget.quick}  # fmt: skip
    path = raw / f"{cell.name}.json"
    if (record := _fresh(path, identity)) is not None:
        return record
    t0 = time.perf_counter()
    where = (cell.world, None) if cell.family else ("S0", cell.evader)
    selection = select_checkpoint(run_dir, *where, budget.select_episodes, EVAL_SEED)
    results = _both_readings(selection["chosen"], "S0", cell.eval_evader, budget.episodes)
    curve = [{k: r[k] for k in ("step", "eval/success_rate", "eval/reward_mean") if k in r}
             for r in read(run_dir) if "eval/success_rate" in r]  # fmt: skip
    meta = _meta(t0, commit, run=str(run_dir), train_wall_clock_s=last["wall_clock_s"], train_machine=last.get("machine"))
    return _write(path, {"identity": identity, "selection": selection, "results": results, "curve": curve, "meta": meta})


def evaluate_table4(cell: Cell, runs: pathlib.Path, raw: pathlib.Path, budget: Budget, commit: str) -> dict:
    """raw/<name>_table4.json: the cell's chosen checkpoint (see evaluate_cell) on each of S0-S5."""
    chosen = evaluate_cell(cell, runs, raw, budget, commit)
    identity = {"of": chosen["identity"], "table4_episodes": budget.table4_episodes}
    path = raw / f"{cell.name}_table4.json"
    if (record := _fresh(path, identity)) is not None:
        return record
    t0 = time.perf_counter()
    policy = chosen["selection"]["chosen"]
    scenarios = {s: _both_readings(policy, s, cell.eval_evader, budget.table4_episodes) for s in TABLE4_SCENARIOS}
    return _write(path, {"identity": identity, "scenarios": scenarios, "meta": _meta(t0, commit, policy=policy)})


def evaluate_heuristic(evader: str, raw: pathlib.Path, budget: Budget, commit: str, table4: bool = False) -> dict:
    """The heuristic on the cells' episodes: S0 (raw/heuristic_<evader>.json), or with `table4` each of
    S0-S5 on Table 4's episodes (raw/heuristic_<evader>_table4.json)."""
    scenarios = TABLE4_SCENARIOS if table4 else ("S0",)
    episodes = budget.table4_episodes if table4 else budget.episodes
    identity = {"policy": "heuristic", "evader": evader, "scenarios": list(scenarios), "episodes": episodes}
    path = raw / (f"heuristic_{evader}" + ("_table4" if table4 else "") + ".json")
    if (record := _fresh(path, identity)) is not None:
        return record
    t0 = time.perf_counter()
    results = {s: _both_readings("heuristic", s, evader, episodes) for s in scenarios}
    return _write(path, {"identity": identity, "scenarios": results, "meta": _meta(t0, commit)})
