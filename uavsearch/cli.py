"""Command line: `uavsearch list | train | evaluate | render | bench`.

Examples::

    uavsearch list
    uavsearch train --algo ngasac --scenario S0 --evader evasive --steps 500000 --seed 0 --run-dir runs/x
    uavsearch evaluate --policy runs/x --scenario S0 --evader evasive --episodes 1000   # best checkpoint
    uavsearch evaluate --policy runs/x:last ...                                         # last checkpoint
    uavsearch evaluate --policy heuristic --scenario S0 --evader evasive --episodes 1000 --seed 0 --out m.json
    uavsearch render --policy heuristic --scenario S0 --evader evasive --seed 0 --out episode.gif
    uavsearch bench env --json
    uavsearch bench update --json
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import subprocess
import sys
import time
from typing import Literal

import tyro


@dataclasses.dataclass(frozen=True)
class ListArgs:
    """Show the scenarios, evader strategies and policies known."""


@dataclasses.dataclass(frozen=True)
class EpisodeArgs:
    """What every episode command needs: a policy, a scenario, an evader and a seed."""

    policy: str = "heuristic"
    """policy name (see `uavsearch list`) or a run directory (`runs/x` best, `runs/x:last` last checkpoint)"""
    scenario: str = "S0"
    """scenario name S0-S5 or a .yaml/.json map file"""
    evader: str = "evasive"
    """evader strategy: random or evasive"""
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


def _check_positive(name: str, value: int) -> None:
    """Raise a clear error for a non-positive count."""
    if value <= 0:
        raise SystemExit(f"error: --{name}={value} must be > 0")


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


def _setup(policy: str, scenario: str, evader: str):
    """(params, policy) for a command, or exit with a clear message."""
    from uavsearch.algorithms.registry import resolve
    from uavsearch.env.scenarios import make

    try:
        return resolve(policy, make(scenario, evader))
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None


def cmd_list(_: ListArgs) -> None:
    """Print what is available."""
    from uavsearch.algorithms.registry import ALGORITHMS, POLICIES
    from uavsearch.env.scenarios import EVADERS, SCENARIOS

    print("scenarios:")
    for k, v in SCENARIOS.items():
        print(f"  {k}  {v.__doc__.split(':', 1)[1].strip().rstrip('.')}")
    print("evaders:   " + ", ".join(EVADERS))
    print("policies:  " + ", ".join(POLICIES))
    print("algorithms (trainable): " + (", ".join(ALGORITHMS) if ALGORITHMS else "none yet"))


def train_args_class(config_cls: type) -> type:
    """The `train` arguments for an algorithm: its config fields, then the run's own."""

    @dataclasses.dataclass(frozen=True)
    class TrainArgs(config_cls):
        """Train (or resume) a run; every Table 2 value is a default and can be overridden."""

        seed: int = 0
        """PRNG seed"""
        run_dir: str = "runs/train"
        """where config.json, metrics.jsonl, tb/ and checkpoints/ go; an unfinished run there resumes"""
        progress: bool = True
        """draw a progress bar"""
        tensorboard: bool = True
        """also write TensorBoard scalars (JSONL is always written)"""

    return TrainArgs


def cmd_train(argv: list[str]) -> dict:
    """Parse `train` arguments for the --algo given, then train or resume the run."""
    from uavsearch.algorithms.common.runner import RunDirError, train_run
    from uavsearch.algorithms.registry import ALGORITHMS, TRAINERS

    algo = "ngasac"
    for i, tok in enumerate(argv):
        if tok == "--algo" and i + 1 < len(argv):
            algo = argv[i + 1]
        elif tok.startswith("--algo="):
            algo = tok.split("=", 1)[1]
    if algo not in TRAINERS:
        raise SystemExit(f"error: --algo={algo!r} is unknown; valid: {', '.join(ALGORITHMS)}")
    config_cls, make_trainer = TRAINERS[algo]
    a = tyro.cli(train_args_class(config_cls), args=argv, prog="uavsearch train")
    fields = {f.name: getattr(a, f.name) for f in dataclasses.fields(config_cls)}
    try:
        trainer = make_trainer(config_cls(**fields).validate())
        meta = train_run(trainer, a.run_dir, a.seed, progress=a.progress, tensorboard=a.tensorboard)
    except (ValueError, RunDirError) as e:
        raise SystemExit(f"error: {e}") from None
    print(f"{algo}: {meta['step']} steps in {meta['wall_clock_s']} s, best eval success {meta['best_success']:.3f}; "
          f"run in {a.run_dir}")  # fmt: skip
    return meta


def cmd_evaluate(a: EvaluateArgs) -> dict:
    """Evaluate and report."""
    import jax

    from uavsearch.evaluation.metrics import aggregate
    from uavsearch.evaluation.rollout import evaluate

    _check_positive("episodes", a.episodes)
    params, policy = _setup(a.policy, a.scenario, a.evader)
    t0 = time.perf_counter()
    rec = evaluate(jax.random.PRNGKey(a.seed), policy, params, a.episodes)
    metrics = aggregate(rec, params)
    meta = {"policy": a.policy, "scenario": a.scenario, "evader": a.evader, "seed": a.seed,
            "wall_clock_s": round(time.perf_counter() - t0, 3)}  # fmt: skip
    _metrics_table(metrics, f"{a.policy} on {a.scenario} ({a.evader}), seed {a.seed}")
    if a.out:
        path = pathlib.Path(a.out)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({**metrics, "meta": meta}, indent=2) + "\n")
    return metrics


def cmd_render(a: RenderArgs) -> None:
    """Record one episode and save its GIF and trajectory PNG."""
    import jax

    from uavsearch.evaluation.rollout import record_episode
    from uavsearch.plotting.trajectories import episode_gif, episode_states, trajectory_figure

    _check_positive("every", a.every)
    params, policy = _setup(a.policy, a.scenario, a.evader)
    rec, s0, traj = record_episode(jax.random.PRNGKey(a.seed), policy, params)
    states = episode_states(jax.tree.map(lambda x: x, s0), traj, int(rec.length))
    gif = pathlib.Path(a.out)
    gif.parent.mkdir(parents=True, exist_ok=True)
    outcome = "success" if bool(rec.success) else ("collision/departure" if bool(rec.collision | rec.departure) else "timeout")
    title = f"{a.policy} on {a.scenario} ({a.evader}), seed {a.seed}: {outcome} at t = {int(rec.length) * params.dt:.0f} s"
    trajectory_figure(states, params, gif.with_suffix(".png"), title)
    episode_gif(states, params, gif, every=a.every)
    print(f"wrote {gif} and {gif.with_suffix('.png')} ({outcome}, return {float(rec.ret):.2f})")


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
    args = tyro.extras.subcommand_cli_from_dict({k: v[0] for k, v in COMMANDS.items()}, args=argv)
    COMMANDS[{v[0]: k for k, v in COMMANDS.items()}[type(args)]][1](args)


if __name__ == "__main__":
    main()
