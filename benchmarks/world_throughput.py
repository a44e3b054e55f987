"""Environment throughput before and after worlds became data, measured in one run, interleaved.

    git worktree add /tmp/base b57a243      # the code before the spec/world split
    python benchmarks/world_throughput.py --base /tmp/base --out benchmarks/results/world_throughput.json

Each round runs, each in a fresh process and in this order: the base checkout's vmapped figure
(`uavsearch.bench.env_throughput --vmapped-only`: S0, the world's values constants of the program), the
same figure of this checkout, then this checkout's world passed as an argument of the program (one
program per spec: `traced`) and S0 in the four searcher slots of S4's spec, one parked (`padded`). The
last two step the same vmapped envs on one device (`jax.jit` over E envs, no pmap), so they compare
with each other and with the `one_device` figure the child prints beside them. Medians over rounds, and
the ratio of each round's figures taken next to each other.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _vmapped(checkout: pathlib.Path, num_envs: int, steps: int, repeats: int) -> float:
    """The vmapped env-steps per second of `uavsearch.bench.env_throughput` run from a checkout."""
    cmd = [sys.executable, "-m", "uavsearch.bench.env_throughput", "--vmapped-only", "--json",
           "--num-envs", str(num_envs), "--steps", str(steps), "--repeats", str(repeats)]  # fmt: skip
    env = dict(os.environ, PYTHONPATH=str(checkout))
    out = subprocess.run(cmd, env=env, cwd=checkout, capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])["vmapped_env_steps_per_s"]


def _child(num_envs: int, steps: int, repeats: int) -> dict:
    """In a child: this checkout's S0 stepped with the world constant, as an argument, and padded to four slots."""
    import jax
    import jax.numpy as jnp

    from uavsearch.bench.env_throughput import _actions, _timer, interleaved
    from uavsearch.env.batched import rollout
    from uavsearch.env.make import make
    from uavsearch.env.world import bind, spec_for

    s0 = make("S0", "evasive")
    four = spec_for([s0, make("S4", "evasive").replace(observed_teammates=2)])

    def checksum(prev_state, out):
        obs, _, reward, *_ = out
        return jnp.sum(reward) + jnp.sum(obs)

    run = jax.jit(lambda key, actions, env: jnp.sum(rollout(key, env, actions, checksum)))
    constant = jax.jit(lambda key, actions: jnp.sum(rollout(key, s0, actions, checksum)))
    k_act, k_env = jax.random.split(jax.random.PRNGKey(0))
    acts3 = jax.jit(_actions(s0, num_envs, steps))(k_act)
    acts4 = jnp.concatenate([acts3, jnp.zeros(acts3.shape[:2] + (1, 2))], axis=2)
    timers = {"constant": _timer(constant, (k_env, acts3), num_envs * steps),
              "traced": _timer(run, (k_env, acts3, bind(s0)), num_envs * steps),
              "padded": _timer(run, (k_env, acts4, bind(s0, four)), num_envs * steps)}  # fmt: skip
    return {k: statistics.median(v) for k, v in interleaved(timers, repeats).items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=pathlib.Path, help="a checkout of the code to compare with (e.g. a git worktree)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--num-envs", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=pathlib.Path)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        print(json.dumps(_child(a.num_envs, a.steps, a.repeats)))
        return
    if a.base is None:
        raise SystemExit("error: --base DIR (a checkout of the older code) is needed")
    t0 = time.perf_counter()
    rounds = []
    for r in range(a.rounds):
        base = _vmapped(a.base, a.num_envs, a.steps, a.repeats)
        new = _vmapped(ROOT, a.num_envs, a.steps, a.repeats)
        cmd = [sys.executable, __file__, "--child", "--num-envs", str(a.num_envs), "--steps", str(a.steps),
               "--repeats", str(a.repeats)]  # fmt: skip
        child = json.loads(subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip().splitlines()[-1])
        rounds.append({"base_vmapped": base, "new_vmapped": new, **{f"new_one_device_{k}": v for k, v in child.items()}})
        print(f"round {r + 1}: {rounds[-1]}", flush=True)
    med = {k: statistics.median(r[k] for r in rounds) for k in rounds[0]}
    ratio = lambda a_, b_: statistics.median(r[a_] / r[b_] for r in rounds)  # noqa: E731
    from uavsearch.provenance import git_commit

    import platform

    result = {
        "command": " ".join(sys.argv), "commit": git_commit(), "base": str(a.base),
        "base_commit": subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=a.base, capture_output=True,
                                      text=True).stdout.strip(),  # fmt: skip
        "machine": f"{platform.machine()}, {os.cpu_count()} cores", "num_envs": a.num_envs, "steps": a.steps,
        "medians_env_steps_per_s": med,
        "new_over_base_vmapped": ratio("new_vmapped", "base_vmapped"),
        "traced_over_constant": ratio("new_one_device_traced", "new_one_device_constant"),
        "padded_over_traced": ratio("new_one_device_padded", "new_one_device_traced"),
        "rounds": rounds, "wall_clock_s": round(time.perf_counter() - t0, 1),
    }  # fmt: skip
    print(json.dumps(result, indent=2))
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
