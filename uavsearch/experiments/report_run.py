"""Report a finished training run beside the heuristic and the paper: 1000-episode evaluation, curves, GIF.

    python -m uavsearch.experiments.report_run --run runs/ngasac_s0_evasive --out results/ngasac_s0_evasive

The reported checkpoint is chosen without the reporting episodes: the run's top candidates (by
their 50-episode training evaluations) are re-evaluated on --select-episodes episodes of their
own key stream (`episodes.select_checkpoint`), and the winner is then evaluated on --episodes
reporting episodes, beside the last checkpoint, the imitated actors it started from (a run with
`--imitation dagger`) and the heuristic. Returns are given in the
scenario's own reading (the default, aligned) and in the paper's, on the same episodes.
Writes under --out: metrics.json (ours, the heuristic's, the paper's, the selection, with
provenance), table.md, curves.png (evaluation reward and success against steps), episode.gif/.png
of the chosen checkpoint, copies of the run's config.json and metrics.jsonl, and the chosen checkpoint in
checkpoint/ (`rundir.keep_chosen`), so that --out is itself a policy (`--policy OUT` flies what it reports).
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import time

import tyro

from uavsearch.algorithms.common.logger import copy_record, read
from uavsearch.episodes import evaluate_both_readings, render_policy, select_checkpoint
from uavsearch.experiments.paper import reported
from uavsearch.plotting.curves import learning_curves
from uavsearch.provenance import git_commit, stamp
from uavsearch.algorithms.common.rundir import RunDir, keep_chosen, seed_dir, seeds_under
from uavsearch.algorithms.common.runner import group_size

ROWS = [("reward", "reward_mean", "reward_std", 1.0), ("paper_reward", "paper_reward_mean", "paper_reward_std", 1.0),
        ("success", "success_rate", None, 100.0),
        ("task_time", "task_time_mean", "task_time_std", 1.0), ("collision_departure", "collision_departure_rate", None, 100.0),
        ("search_time", "search_time_mean", "search_time_std", 1.0),
        ("disappearance_time", "disappearance_time_mean", "disappearance_time_std", 1.0),
        ("focused_time", "focused_time_mean", None, 1.0), ("losses_per_found_episode", "losses_per_found_episode", None, 1.0)]  # fmt: skip


LABELS = {"paper_reward": "reward (paper's reading)"}


def row_label(name: str, scale: float) -> str:
    """A row's label with its unit."""
    return LABELS.get(name, name.replace("_", " ")) + (" %" if scale == 100.0 else (" s" if "time" in name else ""))


def paper_cell(paper: dict, name: str) -> str:
    """The paper's value of a row: its reward stands beside the paper's reading only."""
    if name == "reward":
        return "—"
    return _paper_cell(paper, "reward" if name == "paper_reward" else name)


def _cell(m: dict, mean_key: str, std_key: str | None, scale: float) -> str:
    """'mean ± std' (or a rate in %) of one of our metrics."""
    if m.get(mean_key) is None:
        return "n/a"
    text = f"{scale * m[mean_key]:.2f}" if scale == 1.0 else f"{scale * m[mean_key]:.1f}"
    return text + (f" ± {m[std_key]:.2f}" if std_key and m.get(std_key) is not None else "")


def _paper_cell(p: dict, name: str) -> str:
    """The paper's value of a row."""
    if name not in p:
        return "—"
    v, s = p[name]
    return f"{v}" + (f" ± {s}" if s is not None else "")


def train_command(config: dict, run_dir: str, history=()) -> str:
    """The `uavsearch train` command of a saved config: its scenario, steps and seed, and every other field
    that differs from its default; for one of `train --num-seeds K`'s runs (RUN_DIR/seed_S, trained in a group
    of K as its `history` says), that command with its first seed and RUN_DIR."""
    from uavsearch.algorithms.registry import TRAINERS

    run, group = pathlib.Path(run_dir), group_size(history)
    siblings = seeds_under(run.parent)
    if group > 1 and run == seed_dir(run.parent, config["seed"]) and len(siblings) == group:
        grouped = dict(config, seed=siblings[0])
        return train_command(grouped, str(run.parent)).replace(" --seed ", f" --num-seeds {group} --seed ", 1)

    fields = {f.name: f.default for f in dataclasses.fields(TRAINERS[config["algo"]][0])}
    cmd = f"uavsearch train --algo {config['algo']}"
    for name, default in fields.items():
        value = config.get(name, default)
        if name in ("algo", "env_set") or (value == default and name not in ("scenario", "steps")):
            continue
        cmd += f" --{name.replace('_', '-')} {str(value).lower() if isinstance(value, bool) else value}"
    cmd += f" --seed {config['seed']} --run-dir {run_dir}"
    env_set = config.get("env_set") or []
    return cmd + (" --env-set " + " ".join(env_set) if env_set else "")


@dataclasses.dataclass(frozen=True)
class Args:
    """Report a finished training run beside the heuristic and the paper."""

    run: str
    """the run directory (config.json, metrics.jsonl, checkpoints/)"""
    out: str
    """where the report goes"""
    episodes: int = 1000
    """evaluation episodes per policy"""
    seed: int = 0
    """evaluation seed"""
    select_episodes: int = 300
    """episodes per candidate checkpoint when choosing the reported one (a key stream apart from the reporting one)"""


def main(argv=None) -> None:
    """Choose the run's checkpoint, evaluate it, its last and the heuristic, and write the report."""
    a = tyro.cli(Args, args=argv, prog="python -m uavsearch.experiments.report_run")
    run, out = pathlib.Path(a.run), pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    config = json.loads((run / "config.json").read_text())
    last = RunDir(run).last_meta()
    algo, scenario, asked = config["algo"], config["scenario"], config.get("evader")
    t0 = time.perf_counter()
    selection = select_checkpoint(run, scenario, asked, a.select_episodes, a.seed)
    results = {}
    columns = [(algo, "chosen", selection["chosen"]), (f"{algo} (last)", "last", f"{run}:last")]
    if (RunDir(run).start / "state.npz").exists():  # the imitated actors training started from
        columns.append((f"{algo} (start)", "start", f"{run}:start"))
    for label, _, name in (*columns, ("heuristic", None, "heuristic")):
        results[label], evaluated = evaluate_both_readings(name, scenario, asked, a.episodes, a.seed)
    evader = evaluated["evader"]  # the one the run trained against: its own, or the scenario's when it named none
    paper = reported(algo, evader)
    records = read(run)
    learning_curves({algo: records}, out / "curves.png", f"{algo} on {scenario} ({evader}), seed {config['seed']}",
                    reference={"heuristic": results["heuristic"]["success_rate"]} | (
                        {"paper": paper["success"][0] / 100} if "success" in paper else {}))  # fmt: skip
    render_policy(selection["chosen"], out / "episode.gif", scenario, None if evader == "either" else evader, a.seed)
    copy_record(run, out)
    keep_chosen(selection["chosen"], out)
    train_cmd = train_command(config, a.run, last.get("history", []))
    env_set = config.get("env_set") or []
    meta = {"train_command": train_cmd, "report_command": f"python -m uavsearch.experiments.report_run --run {a.run} "
            f"--out {a.out} --episodes {a.episodes} --seed {a.seed} --select-episodes {a.select_episodes}",
            "selection": selection, "train_commits": last.get("commits"), "train_history": last.get("history", []),
            "report_commit": git_commit(), "train_wall_clock_s": last["wall_clock_s"], "train_steps": last["step"],
            "train_machine": last.get("machine"), "eval_episodes": a.episodes,
            "eval_seed": a.seed, "report_wall_clock_s": round(time.perf_counter() - t0, 1),
            **stamp("report_")}  # fmt: skip
    (out / "metrics.json").write_text(json.dumps({"results": results, "paper": paper, "meta": meta}, indent=2) + "\n")
    ours = [label for label, _, _ in columns] + ["heuristic"]
    heads = [f"{algo} (ours, {which})" for _, which, _ in columns] + ["heuristic (ours)"]
    lines = [f"| metric ({scenario}, {evader}) | {' | '.join(heads)} | {algo} (paper) |", "|---" * (len(heads) + 2) + "|"]
    for name, mk, sk, scale in ROWS:
        cells = " | ".join(_cell(results[k], mk, sk, scale) for k in ours)
        lines.append(f"| {row_label(name, scale)} | {cells} | {paper_cell(paper, name)} |")
    chosen = ", ".join(f"{s}: {100 * c['training_eval']:.0f} → {100 * c['selection']:.1f}%"
                       for s, c in selection["candidates"].items())  # fmt: skip
    lines += ["", f"{a.episodes} episodes each, evaluation seed {a.seed}; the chosen checkpoint is step "
              f"{selection['step']} of {last['step']}, the best of the candidates re-evaluated on {a.select_episodes} "
              f"episodes of their own (step: training evaluation on {config.get('eval_episodes', 50)} → selection "
              f"success: {chosen}); training {last['wall_clock_s'] / 60:.0f} min on {last.get('machine')}; "
              f"commits {', '.join(last.get('commits') or [])}.", f"Train: `{train_cmd}`", f"Report: `{meta['report_command']}`"]  # fmt: skip
    if env_set:
        lines.append(f"Trained with `--env-set {' '.join(env_set)}`; every column of ours is evaluated under "
                     f"{scenario}'s own parameters (with the policy's observation and action settings), so their "
                     f"rewards are counted the same way.")  # fmt: skip
    (out / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
