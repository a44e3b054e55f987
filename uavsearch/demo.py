"""`make demo`: a short NGASAC training on S0, evaluated beside the shipped pretrained policies, the
heuristic and random, and a policy trained on the family of worlds beside the heuristic on a map it never saw.

Writes under --out: ngasac/ (the run: config, metrics.jsonl, tb/, checkpoints/), metrics.json and
metrics.md (the table), curves.png (the learning curve), episode.gif / episode.png (the trained
policy), pretrained_<evader>.gif / .png (the pretrained NGASAC of each evader), heuristic.gif /
heuristic.png, and generalist.gif / .png (the family-trained policy on the unseen map). A finished demo
run is reused, never overwritten.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import time

import tyro

from uavsearch.algorithms import pretrained
from uavsearch.algorithms.common.logger import read
from uavsearch.algorithms.common.runner import RunDirError, train_unless_finished
from uavsearch.algorithms.sac.config import SACConfig
from uavsearch.algorithms.sac.train import make_trainer
from uavsearch.episodes import evaluate_policy, render_policy
from uavsearch.plotting.curves import learning_curves
from uavsearch.provenance import git_commit, stamp

KEYS = ("success_rate", "reward_mean", "task_time_mean", "collision_departure_rate", "search_time_mean",
        "disappearance_time_mean")  # fmt: skip


def _fmt(v) -> str:
    """A table cell."""
    return "n/a" if v is None else f"{v:.3f}"


def _train(run_dir: pathlib.Path, steps: int, seed: int) -> None:
    """Train the demo's NGASAC run unless a finished one is already there."""
    cfg = SACConfig(algo="ngasac", scenario="S0", evader="evasive", steps=steps, buffer_size=steps,
                    eval_every=max(steps // 4, 1), eval_episodes=50)  # fmt: skip
    try:
        if train_unless_finished(make_trainer(cfg), run_dir, seed) is None:
            print(f"{run_dir} holds a finished demo run; reusing it")
    except RunDirError as e:
        raise SystemExit(f"error: {e}") from None


@dataclasses.dataclass(frozen=True)
class DemoArgs:
    """A short NGASAC training on S0, evaluated beside the heuristic and random policies."""

    out: str = "runs/demo"
    """output directory (a finished demo run there is reused)"""
    train_steps: int = 20_000
    """NGASAC training steps (0: evaluate the fixed policies only)"""
    episodes: int = 1000
    """evaluation episodes per policy and evader"""
    seed: int = 0
    """PRNG seed of the training and the evaluations"""
    pretrained: bool = True
    """evaluate the shipped pretrained policies of each evader too (`uavsearch list` names them)"""
    generalist: str = "pretrained:mappo-family"
    """a policy trained on the family of worlds, evaluated beside the heuristic on --unseen ("": none)"""
    unseen: str = "S2"
    """the map the generalist never trained on (a scenario or a map file), flown with its own evader and team"""


def main(argv=None) -> None:
    """Run the demo."""
    from uavsearch.compiled import use_persistent_cache

    use_persistent_cache()
    a = tyro.cli(DemoArgs, args=argv, prog="python -m uavsearch.demo")
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    run_dir = out / "ngasac"
    if a.train_steps > 0:
        _train(run_dir, a.train_steps, a.seed)
    results, gifs = {}, ["heuristic.gif"]
    for evader in ("random", "evasive"):
        shipped = [pretrained.PREFIX + n for n in pretrained.names() if pretrained.reported(n)["evader"] == evader]
        policies = (["ngasac"] if a.train_steps > 0 else []) + (shipped if a.pretrained else []) + ["heuristic", "random"]
        for policy in policies:
            name = str(run_dir) if policy == "ngasac" else policy
            results[f"{policy} / S0 {evader}"] = evaluate_policy(name, "S0", evader, a.episodes, a.seed)[0]
        if a.pretrained and (ngasac := [p for p in shipped if "ngasac" in p]):
            render_policy(ngasac[0], out / f"pretrained_{evader}.gif", "S0", evader, a.seed)
            gifs.append(f"pretrained_{evader}.gif")
    render_policy("heuristic", out / "heuristic.gif", "S0", "evasive", a.seed)
    if a.generalist:
        for policy in (a.generalist, "heuristic"):
            results[f"{policy} / {a.unseen}"] = evaluate_policy(policy, a.unseen, None, a.episodes, a.seed)[0]
        render_policy(a.generalist, out / "generalist.gif", a.unseen, None, a.seed)
        gifs.append("generalist.gif")
    if a.train_steps > 0:
        render_policy(str(run_dir), out / "episode.gif", "S0", "evasive", a.seed)
        learning_curves({"ngasac": read(run_dir)}, out / "curves.png", f"NGASAC on S0 (evasive), {a.train_steps} steps, seed {a.seed}")
    meta = {"command": f"python -m uavsearch.demo --out {a.out} --train-steps {a.train_steps} --episodes {a.episodes} "
            f"--seed {a.seed}" + ("" if a.pretrained else " --no-pretrained") + f" --generalist '{a.generalist}' --unseen {a.unseen}", "commit": git_commit(), "seed": a.seed, "wall_clock_s": round(time.perf_counter() - t0, 1),
            **stamp()}  # fmt: skip
    (out / "metrics.json").write_text(json.dumps({"results": results, "meta": meta}, indent=2) + "\n")
    lines = ["| policy / world | " + " | ".join(KEYS) + " |", "|---" * (len(KEYS) + 1) + "|"]
    lines += [f"| {name} | " + " | ".join(_fmt(m[k]) for k in KEYS) + " |" for name, m in results.items()]
    trained = f"NGASAC trained {a.train_steps} steps on the evasive evader; " if a.train_steps > 0 else ""
    unseen = f"; {a.generalist} was trained on family:train, never on {a.unseen}" if a.generalist else ""
    lines += ["", f"{a.episodes} episodes each, seed {a.seed}; {trained}commit {meta['commit']}; {meta['wall_clock_s']} s{unseen}."]
    (out / "metrics.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {out}/metrics.json, metrics.md, {', '.join(gifs)}" + (", curves.png, episode.gif" if a.train_steps > 0 else ""))


if __name__ == "__main__":
    main()
