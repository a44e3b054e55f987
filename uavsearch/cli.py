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
    """evader strategy: random or evasive (default: the scenario's own; evasive for S0-S5)"""
    seed: int = 0
    """PRNG seed"""


@dataclasses.dataclass(frozen=True)
class EvaluateArgs(EpisodeArgs):
    """Evaluate a policy over many episodes and print (and save) the metrics table."""

    episodes: int = 1000
    """number of episodes (one vmapped rollout)"""
    out: str | None = None
    """write the metrics as JSON to this path"""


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
        print(f"  {pretrained.PREFIX}{name}  {100 * r['success_rate']:.1f}% success on {r['scenario']} ({r['evader']}), "
              f"{r['episodes']} episodes, seed {r['seed']}; trained by `{r['train_command']}`")


def cmd_train(argv: list[str]) -> dict:
    """Parse `train` arguments (every algorithm's options, see cli_train.py), then train or resume the run."""
    from uavsearch.algorithms.common.runner import RunDirError, train_run
    from uavsearch.algorithms.registry import TRAINERS
    from uavsearch.cli_train import config_of, train_args_class

    configs = {name: cls for name, (cls, _) in TRAINERS.items()}
    a = tyro.cli(train_args_class(configs), args=argv, prog="uavsearch train")
    try:
        config, run = config_of(a, configs)
        trainer = TRAINERS[config.algo][1](config)
        meta = train_run(trainer, run.run_dir, run.seed, progress=run.progress, tensorboard=run.tensorboard)
    except (ValueError, RunDirError) as e:
        raise SystemExit(f"error: {e}") from None
    print(f"{config.algo}: {meta['step']} steps in {meta['wall_clock_s']} s, best eval success {meta['best_success']:.3f}; "
          f"run in {run.run_dir}")  # fmt: skip
    return meta


def cmd_evaluate(a: EvaluateArgs) -> dict:
    """Evaluate and report."""
    from uavsearch.episodes import evaluate_policy

    try:
        metrics, meta = evaluate_policy(a.policy, a.scenario, a.evader, a.episodes, a.seed, a.out)
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None
    _metrics_table(metrics, f"{a.policy} on {a.scenario} ({meta['evader']}), seed {a.seed}")
    return metrics


def cmd_render(a: RenderArgs) -> None:
    """Record one episode and save its GIF and trajectory PNG."""
    from uavsearch.episodes import render_policy

    try:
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


COMMANDS = {
    "list": (ListArgs, cmd_list),
    "evaluate": (EvaluateArgs, cmd_evaluate),
    "render": (RenderArgs, cmd_render),
    "bench": (BenchArgs, cmd_bench),
}


def main(argv: list[str] | None = None) -> None:
    """Entry point of the `uavsearch` command."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["train"]:
        cmd_train(argv[1:])
        return
    if argv[:1] == ["reproduce"]:
        from uavsearch.experiments.reproduce.run import main as reproduce

        reproduce(argv[1:])
        return
    args = tyro.extras.subcommand_cli_from_dict({k: v[0] for k, v in COMMANDS.items()}, args=argv)
    COMMANDS[{v[0]: k for k, v in COMMANDS.items()}[type(args)]][1](args)


if __name__ == "__main__":
    main()
