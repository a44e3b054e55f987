"""`make demo`: evaluate the heuristic and random policies on S0 for both evaders, render one episode.

Writes under --out: metrics.json, metrics.md (the table), episode.gif and episode.png.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import platform
import time

from uavsearch.cli import EvaluateArgs, RenderArgs, cmd_evaluate, cmd_render
from uavsearch.provenance import git_commit

KEYS = ("success_rate", "reward_mean", "task_time_mean", "collision_departure_rate", "search_time_mean",
        "disappearance_time_mean")  # fmt: skip


def _fmt(v) -> str:
    """A table cell."""
    return "n/a" if v is None else f"{v:.3f}"


def main(argv=None) -> None:
    """Run the demo."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="runs/demo")
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results = {}
    for evader in ("random", "evasive"):
        for policy in ("heuristic", "random"):
            results[f"{policy}/{evader}"] = cmd_evaluate(
                EvaluateArgs(policy=policy, scenario="S0", evader=evader, episodes=a.episodes, seed=a.seed)
            )
    cmd_render(RenderArgs(policy="heuristic", scenario="S0", evader="evasive", seed=a.seed, out=str(out / "episode.gif")))
    meta = {"command": f"python -m uavsearch.demo --out {a.out} --episodes {a.episodes} --seed {a.seed}",
            "commit": git_commit(), "seed": a.seed, "wall_clock_s": round(time.perf_counter() - t0, 1),
            "machine": f"{platform.machine()}, {platform.system()}"}  # fmt: skip
    (out / "metrics.json").write_text(json.dumps({"results": results, "meta": meta}, indent=2) + "\n")
    lines = ["| policy / evader | " + " | ".join(KEYS) + " |", "|---" * (len(KEYS) + 1) + "|"]
    lines += [f"| {name} | " + " | ".join(_fmt(m[k]) for k in KEYS) + " |" for name, m in results.items()]
    lines += ["", f"S0, {a.episodes} episodes each, seed {a.seed}; commit {meta['commit']}; {meta['wall_clock_s']} s."]
    (out / "metrics.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {out}/metrics.json, metrics.md, episode.gif, episode.png")


if __name__ == "__main__":
    main()
