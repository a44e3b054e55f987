"""Command line: `uavsearch list | train | evaluate | render | bench | reproduce`.

Examples::

    uavsearch list
    uavsearch train --algo ngasac --scenario S0 --evader evasive --steps 500000 --seed 0 --run-dir runs/x
    uavsearch evaluate --policy runs/x --scenario S0 --evader evasive --episodes 1000   # best checkpoint
    uavsearch evaluate --policy runs/x:last ...                                         # last checkpoint
    uavsearch evaluate --policy heuristic --scenario S0 --evader evasive --episodes 1000 --seed 0 --out m.json
    uavsearch evaluate --policy pretrained:mappo-evasive --evader evasive                # shipped in the package
    uavsearch render --policy heuristic --scenario S0 --evader evasive --seed 0 --out episode.gif
    uavsearch bench env --json
    uavsearch bench update --json
    uavsearch reproduce table3 --seeds 3 --out results/paper --runs runs/paper     # see experiments/reproduce/
"""

from __future__ import annotations

import dataclasses
import pathlib
import subprocess
import sys
from typing import Literal

import tyro


@dataclasses.dataclass(frozen=True)
class ListArgs:
    """Show the scenarios, evader strategies and policies known."""


@dataclasses.dataclass(frozen=True)
class EpisodeArgs:
    """What every episode command needs: a policy, a scenario, an evader and a seed."""

    policy: str = "heuristic"
    """policy name, pretrained:NAME (see `uavsearch list`) or a run directory (`runs/x` best, `runs/x:last` last)"""
    scenario: str = "S0"
    """scenario name S0-S5 or a .yaml/.json map file"""
    evader: str | None = None
    """evader strategy: random or evasive; None keeps the scenario's own (evasive for S0-S5)"""
    seed: int = 0
    """PRNG seed"""


@dataclasses.dataclass(frozen=True)
class EvaluateArgs(EpisodeArgs):
    """Evaluate a policy over many episodes and print (and save) the metrics table."""

    episodes: int = 1000
    """number of episodes (one vmapped rollout; per world with --scenarios)"""
    out: str | None = None
    """write the metrics as JSON to this path"""
    scenarios: tuple[str, ...] = ()
    """evaluate in each of these worlds instead of --scenario (names or map files): one table, one program per spec"""


@dataclasses.dataclass(frozen=True)
class RenderArgs(EpisodeArgs):
    """Render one episode as a GIF, with the trajectory figure (PNG) beside it."""

    out: str = "episode.gif"
    """GIF path; the PNG is written beside it with the same stem"""
    every: int = 1
    """draw one frame every this many steps"""


@dataclasses.dataclass(frozen=True)
class BenchArgs:
    """Run a benchmark and print its JSON."""

    which: tyro.conf.Positional[Literal["env", "update"]] = "env"
    """benchmark to run: env (environment throughput) or update (update latency of every trainer)"""
    json: bool = False
    """print only the JSON object"""
    out: str | None = None
    """also write the JSON to this path"""


def _metrics_table(metrics: dict, title: str) -> None:
    """Print metrics as a rich table."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title)
    table.add_column("metric")
    table.add_column("value", justify="right")
    for k, v in metrics.items():
        if isinstance(v, list):
            v = "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
        table.add_row(k, f"{v:.4g}" if isinstance(v, float) else str(v))
    Console().print(table)


def _warn_unread(scenario: str, evader: str | None, overrides: dict | None = None) -> None:
    """A one-line warning for each change of the user's (a map file's key, an --env-set item) that changes nothing."""
    from uavsearch.env.make import unread_changes
    from uavsearch.notices import warn

    for line in unread_changes(scenario, evader, **(overrides or {})):
        warn(line)


def cmd_list(_: ListArgs) -> None:
    """Print what is available."""
    from uavsearch.algorithms import pretrained
    from uavsearch.algorithms.registry import ALGORITHMS, POLICIES
    from uavsearch.env.scenarios import EVADERS, SCENARIOS

    print("scenarios:")
    for k, v in SCENARIOS.items():
        print(f"  {k}  {v.__doc__.split(':', 1)[1].strip().rstrip('.')}")
    print("evaders:   " + ", ".join(EVADERS))
    print("policies:  " + ", ".join(POLICIES))
    print("algorithms (trainable): " + (", ".join(ALGORITHMS) if ALGORITHMS else "none yet"))
    print("pretrained (in the package):")
    for name in pretrained.names():
        r = pretrained.reported(name)
        print(f"  {pretrained.PREFIX}{name}  {100 * r['success_rate']:.1f}% success on {r['scenario']} ({r['evader'] or 'either evader'}), "
              f"{r['episodes']} episodes, seed {r['seed']}; trained by `{r['train_command']}`")


def cmd_train(argv: list[str]) -> dict | list[dict] | None:
    """Parse `train` arguments (every algorithm's options, see cli_train.py), then train, resume or extend the run
    (None, and nothing touched, when it holds this config's finished run)."""
    from uavsearch.algorithms.common.runner import FinishedRunError, RunDirError, train_run
    from uavsearch.algorithms.registry import TRAINERS
    from uavsearch.cli_train import config_of, train_args_class

    configs = {name: cls for name, (cls, _) in TRAINERS.items()}
    a = tyro.cli(train_args_class(configs), args=argv, prog="uavsearch train")
    try:
        config, run = config_of(a, configs)
        _warn_unread(config.scenario, config.evader, config.env_overrides())
        trainer = TRAINERS[config.algo][1](config)
        if run.num_seeds != 1:
            return _train_seeds(trainer, run)
        meta = train_run(trainer, run.run_dir, run.seed, progress=run.progress, tensorboard=run.tensorboard,
                         start_from=run.start_from)  # fmt: skip
    except FinishedRunError as e:
        print(e)
        return None
    except (ValueError, RunDirError) as e:
        raise SystemExit(f"error: {e}") from None
    print(f"{config.algo}: {meta['step']} steps in {meta['wall_clock_s']} s, best eval success {meta['best_success']:.3f}; "
          f"run in {run.run_dir}")  # fmt: skip
    return meta


def _train_seeds(trainer, run) -> list[dict] | None:
    """`train --num-seeds K`: seeds seed..seed+K-1 in one vmapped program (`runner.train_missing`), each into
    RUN_DIR/seed_S; the finished ones are left as they are (None when every one is)."""
    from uavsearch.algorithms.common.rundir import RunDir, seed_dir
    from uavsearch.algorithms.common.runner import train_missing

    if run.num_seeds < 1:
        raise ValueError(f"--num-seeds={run.num_seeds} must be >= 1")
    if run.start_from is not None:
        raise ValueError(f"--from={run.start_from!r} goes on from one run's checkpoint: with --num-seeds="
                         f"{run.num_seeds}, rerun the damaged seed's run dir alone")  # fmt: skip
    seeds = [run.seed + i for i in range(run.num_seeds)]
    dirs = [seed_dir(run.run_dir, s) for s in seeds]
    if not train_missing([(trainer, s, d) for s, d in zip(seeds, dirs)], run.progress, run.tensorboard):
        print(f"{run.run_dir}: every seed's run ({', '.join(map(str, seeds))}) is finished; nothing to do")
        return None
    metas = [RunDir(d).last_meta() for d in dirs]
    for d, meta in zip(dirs, metas):
        print(f"{trainer.config.algo}: {meta['step']} steps in {meta['wall_clock_s']} s, best eval success "
              f"{meta['best_success']:.3f}; run in {d}")  # fmt: skip
    return metas


# the paper's six metrics (Table 3), as a table across worlds shows them: (heading, key, scale)
SIX_METRICS = (("success %", "success_rate", 100), ("reward", "reward_mean", 1), ("task s", "task_time_mean", 1),
               ("crash %", "collision_departure_rate", 100), ("search s", "search_time_mean", 1),
               ("lost s", "disappearance_time_mean", 1))  # fmt: skip


def _worlds_table(results: dict, title: str) -> None:
    """Print the six metrics of each world as one rich table ("n/a" where a world's episodes define none, as the lost
    time of episodes that never lost the evader)."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title)
    table.add_column("world", no_wrap=True)
    table.add_column("evader", no_wrap=True)
    for heading, _, _ in SIX_METRICS:
        table.add_column(heading, justify="right")
    for name, m in results.items():
        table.add_row(name, m["evader"], *("n/a" if m[k] is None else f"{m[k] * s:.4g}" for _, k, s in SIX_METRICS))
    Console().print(table)


def cmd_evaluate(a: EvaluateArgs) -> dict:
    """Evaluate and report."""
    from uavsearch.episodes import evaluate_policy, evaluate_worlds

    if a.scenarios:
        try:
            for name in a.scenarios:
                _warn_unread(name, a.evader)
            results, meta = evaluate_worlds(a.policy, a.scenarios, a.evader, a.episodes, a.seed, a.out)
        except ValueError as e:
            raise SystemExit(f"error: {e}") from None
        _worlds_table(results, f"{a.policy}, {a.episodes} episodes per world, seed {a.seed} ({meta['programs']} "
                               f"compiled rollout{'s' * (meta['programs'] != 1)})")  # fmt: skip
        return results
    try:
        _warn_unread(a.scenario, a.evader)
        metrics, meta = evaluate_policy(a.policy, a.scenario, a.evader, a.episodes, a.seed, a.out)
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None
    _metrics_table(metrics, f"{a.policy} on {a.scenario} ({meta['evader']}), seed {a.seed}")
    return metrics


def cmd_render(a: RenderArgs) -> None:
    """Record one episode and save its GIF and trajectory PNG."""
    from uavsearch.episodes import render_policy

    try:
        _warn_unread(a.scenario, a.evader)
        r = render_policy(a.policy, a.out, a.scenario, a.evader, a.seed, a.every)
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None
    print(f"wrote {r['gif']} and {r['png']} ({r['outcome']}, return {r['return']:.2f})")


def cmd_bench(a: BenchArgs) -> None:
    """Run the benchmark in a fresh process (it sets XLA's CPU device count before JAX starts)."""
    module = {"env": "uavsearch.bench.env_throughput", "update": "uavsearch.bench.update_latency"}[a.which]
    cmd = [sys.executable, "-m", module]
    cmd += ["--json"] if a.json else []
    cmd += ["--out", a.out] if a.out else []
    raise SystemExit(subprocess.call(cmd))


@dataclasses.dataclass(frozen=True)
class TrainHelp:
    """Train (or resume) a run of any algorithm; `uavsearch train --help` lists every option."""


@dataclasses.dataclass(frozen=True)
class ReproduceHelp:
    """Regenerate the paper's tables and figures beside its numbers; `uavsearch reproduce --help` for its options."""


# train and reproduce parse their own arguments (their option lists are built from the registry and the
# plan); they stand here so that the top-level help and the hint on a mistyped command name them
OWN_PARSERS = {"train": TrainHelp, "reproduce": ReproduceHelp}

COMMANDS = {
    "list": (ListArgs, cmd_list),
    "evaluate": (EvaluateArgs, cmd_evaluate),
    "render": (RenderArgs, cmd_render),
    "bench": (BenchArgs, cmd_bench),
}


def main(argv: list[str] | None = None) -> None:
    """Entry point of the `uavsearch` command (compiled programs persist between calls: `compiled.use_persistent_cache`,
    and so do the executables and start layouts a repeated command would make again: `stored`)."""
    from uavsearch import stored
    from uavsearch.compiled import use_persistent_cache

    use_persistent_cache()
    stored.enable()
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["train"]:
        cmd_train(argv[1:])
        return
    if argv[:1] == ["reproduce"]:
        from uavsearch.experiments.reproduce.run import main as reproduce

        reproduce(argv[1:])
        return
    classes = {"list": ListArgs, **OWN_PARSERS, **{k: v[0] for k, v in COMMANDS.items()}}
    args = tyro.extras.subcommand_cli_from_dict(classes, args=argv, prog="uavsearch")
    COMMANDS[{v[0]: k for k, v in COMMANDS.items()}[type(args)]][1](args)


if __name__ == "__main__":
    main()
