"""Which reading of the reward teaches the task: one algorithm trained under several env settings and seeds.

    python -m uavsearch.experiments.reward_screen --algo mappo --seeds 0 1 \
        --variants paper= m2=area_unit=m2 difference=approach_reward=difference --out results/reward_screen

Each variant is NAME=SETTINGS, SETTINGS a comma-separated list of KEY=VALUE items (empty for
the scenario as it is): a KEY that names a field of the algorithm's config sets it (e.g.
`imitation=dagger`), any other is an `--env-set` item. Every (variant, seed) is a run `RUNS_DIR/ALGO_NAME_sSEED` (one runs dir per
scenario and evader), trained unless a finished one with the same config is already there (it is
reused, never overwritten). The runs still to train that share one program -- the variants that change
only the world's values (reward readings and coefficients, the evader...), every seed -- train together,
vmapped in one program (`runner.train_runs`); a variant that changes the algorithm's config or a shape
(the spec) trains in its own. MAPPO is the default because it trains 5e5 steps in about a minute on
2 cores, so a screen of many settings costs less than one NGASAC run. Writes under --out: table.md
(per variant over the seeds: the mean evaluation success over the whole run and over its last 10
evaluations, and the best; each seed's figures), curves.png (evaluation success and reward
averaged over the seeds), summary.json (each run's training wall-clock, commits and machine; the
wall-clock of this call, which reuses what is trained), and each run's config.json and
metrics.jsonl under runs/, so the figures can be redrawn from what is committed.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import statistics
import time

import tyro

from uavsearch.algorithms.common.logger import copy_record, read
from uavsearch.algorithms.common.runner import RunDirError, train_missing
from uavsearch.algorithms.registry import TRAINERS, make_config
from uavsearch.env.params import parse_overrides
from uavsearch.plotting.curves import learning_curves
from uavsearch.provenance import git_commit, stamp
from uavsearch.algorithms.common.rundir import RunDir

LAST = 10  # evaluations at the end of a run that the "late" column averages


def parse_variants(items: list[str]) -> dict[str, tuple[str, ...]]:
    """['name=k=v,k=v', 'paper=', ...] -> {name: ('k=v', 'k=v')}; a ValueError names a bad item."""
    out = {}
    for item in items:
        name, sep, settings = item.partition("=")
        if not sep or not name:
            raise ValueError(f"variants item {item!r} must look like NAME=KEY=VALUE[,KEY=VALUE] or NAME=")
        if name in out:
            raise ValueError(f"variants name {name!r} appears twice")
        out[name] = tuple(s for s in settings.split(",") if s)
    return out


def split_settings(algo: str, settings: tuple[str, ...]) -> tuple[dict, tuple[str, ...]]:
    """(config fields typed by their declarations, env_set items) of a variant's KEY=VALUE settings."""
    cls = TRAINERS[algo][0]
    names = {f.name for f in dataclasses.fields(cls)}
    own = [s for s in settings if s.partition("=")[0] in names]
    return parse_overrides(own, cls, "variants"), tuple(s for s in settings if s not in own)


def trainer_of(algo: str, where: tuple[str, str], settings: tuple[str, ...], steps: int):
    """The trainer of a variant's settings (where = (scenario, evader))."""
    fields, env_set = split_settings(algo, settings)
    config = make_config(algo, **{"scenario": where[0], "evader": where[1], "steps": steps, **fields, "env_set": env_set})
    return TRAINERS[algo][1](config)


def _evals(records: list[dict]) -> list[dict]:
    return [r for r in records if r.get("eval/success_rate") is not None]


def seed_figures(records: list[dict]) -> dict:
    """Mean evaluation success over the run and over its last LAST evaluations, and the best (with its step)."""
    ev = _evals(records)
    success = [r["eval/success_rate"] for r in ev]
    best = max(ev, key=lambda r: r["eval/success_rate"])
    return {"mean": statistics.fmean(success), "late": statistics.fmean(success[-LAST:]),
            "best": best["eval/success_rate"], "best_step": best["step"], "steps": ev[-1]["step"]}  # fmt: skip


def seed_average(runs: list[list[dict]]) -> list[dict]:
    """Evaluation records averaged over seeds at the steps every seed reached."""
    evs = [{r["step"]: r for r in _evals(recs)} for recs in runs]
    steps = sorted(set.intersection(*(set(e) for e in evs)))
    keys = ("eval/success_rate", "eval/reward_mean")
    return [{"step": s, **{k: statistics.fmean(e[s][k] for e in evs) for k in keys}} for s in steps]


def _pm(values: list[float]) -> str:
    """'mean ± sd' in percent (sd over seeds; no sd for one seed)."""
    m = 100 * statistics.fmean(values)
    return f"{m:.1f}%" if len(values) < 2 else f"{m:.1f} ± {100 * statistics.stdev(values):.1f}%"


def table(summary: dict[str, dict]) -> str:
    """The markdown table of a screen."""
    head = f"| variant | settings | seeds | mean eval success (whole run) | mean of last {LAST} evals | "
    head += f"best (seed, step) | per seed: whole / last {LAST} |"
    lines = [head, "|---|---|---|---|---|---|---|"]  # fmt: skip
    for name, v in summary.items():
        seeds = v["seeds"]
        best_seed = max(seeds, key=lambda s: seeds[s]["best"])
        per_seed = "; ".join(
            f"s{s}: {100 * f['mean']:.0f} / {100 * f['late']:.0f}%" for s, f in seeds.items()
        )
        lines.append(f"| {name} | {' '.join(v['env_set']) or '(as the scenario)'} | {len(seeds)} | "
                     f"{_pm([f['mean'] for f in seeds.values()])} | {_pm([f['late'] for f in seeds.values()])} | "
                     f"{100 * seeds[best_seed]['best']:.0f}% (s{best_seed}, {seeds[best_seed]['best_step']}) | {per_seed} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def screen(algo: str, variants: dict[str, tuple[str, ...]], seeds: list[int], steps: int,
           runs_dir: pathlib.Path, out: pathlib.Path, where: tuple[str, str] = ("S0", "evasive")) -> dict:  # fmt: skip
    """Train what is missing, then write the table, the figure and the copies; return the summary."""
    t0 = time.perf_counter()
    dirs = {(name, seed): runs_dir / f"{algo}_{name}_s{seed}" for name in variants for seed in seeds}
    trainers = {name: trainer_of(algo, where, env_set, steps) for name, env_set in variants.items()}
    train_missing([(trainers[name], seed, d) for (name, seed), d in dirs.items()], progress=False, tensorboard=False)
    summary, averaged = {}, {}
    for name, env_set in variants.items():
        records, metas = {}, {}
        for seed in seeds:
            run_dir = dirs[name, seed]
            records[seed] = read(run_dir)
            metas[seed] = RunDir(run_dir).last_meta()
            copy_record(run_dir, out / "runs" / run_dir.name)
        figures = {s: {**seed_figures(r), "wall_clock_s": metas[s]["wall_clock_s"], "commits": metas[s].get("commits"),
                       "train_machine": metas[s].get("machine")} for s, r in records.items()}  # fmt: skip
        summary[name] = {"env_set": list(env_set), "seeds": figures}
        averaged[name] = seed_average(list(records.values()))
    out.mkdir(parents=True, exist_ok=True)
    learning_curves(
        averaged,
        out / "curves.png",
        f"{algo} on {where[0]} ({where[1]}), mean over seeds {seeds}, 50 episodes per evaluation",
    )
    text = table(summary)
    cmd = (f"python -m uavsearch.experiments.reward_screen --algo {algo} --scenario {where[0]} --evader {where[1]} "
           f"--steps {steps} --seeds "
           f"{' '.join(map(str, seeds))} --runs-dir {runs_dir} --variants "
           + " ".join(f"{n}={','.join(s)}" for n, s in variants.items()) + f" --out {out}")  # fmt: skip
    meta = {"command": cmd, "commit": git_commit(), **stamp(),
            "this_call_wall_clock_s": round(time.perf_counter() - t0, 1)}  # fmt: skip
    (out / "table.md").write_text(
        text
        + f"\n{algo}, {steps} steps per run, {where[0]} against the {where[1]} evader, evaluation every 1e4 steps on 50 "
        f"episodes. `{cmd}` at {meta['commit']}.\n"
    )
    (out / "summary.json").write_text(json.dumps({"summary": summary, "meta": meta}, indent=2) + "\n")
    return summary


@dataclasses.dataclass(frozen=True)
class Args:
    """Train one algorithm under several reward settings and seeds, then tabulate."""

    variants: tuple[str, ...]
    """NAME=SETTINGS items (SETTINGS: comma-separated KEY=VALUE changes of the config's fields or of EnvParams)"""
    out: str
    """where the summary, table and curves go"""
    algo: str = "mappo"
    """a registered algorithm"""
    seeds: tuple[int, ...] = (0, 1)
    scenario: str = "S0"
    evader: str = "evasive"
    steps: int = 500_000
    runs_dir: str = "runs/reward_screen"

def main(argv=None) -> dict:
    """Parse the arguments and run the screen."""
    a = tyro.cli(Args, args=argv, prog="python -m uavsearch.experiments.reward_screen")
    try:
        variants = parse_variants(a.variants)
        summary = screen(a.algo, variants, a.seeds, a.steps, pathlib.Path(a.runs_dir), pathlib.Path(a.out),
                         (a.scenario, a.evader))  # fmt: skip
    except (ValueError, RunDirError) as e:  # a bad setting, or a run dir that holds another config
        raise SystemExit(f"error: {e}") from None
    print(table(summary))
    return summary


if __name__ == "__main__":
    main()
