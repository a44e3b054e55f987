"""What computing every reward reading costs a step: S0's rollout as it is (`reward.reward_of` computes every
reading and selects the world's) against one that switches on the world's reading (`lax.switch`, so one
world's batch computes one reading), both with the world a constant and traced, interleaved in one process.

    python benchmarks/reward_branches.py --out benchmarks/results/reward_branches.json

One device, `--num-envs` auto-resetting
environments for `--steps` steps with random actions (`uavsearch.bench.env_throughput`'s rollout and
timer); reports the medians and the median per-round ratio of each variant to the step as it is.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import platform
import statistics
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--num-envs", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    import jax

    import uavsearch.env.core as core
    from uavsearch.bench.env_throughput import _actions, _rollout, _timer
    from uavsearch.bench.report import emit, interleaved
    from uavsearch.env.make import make
    from uavsearch.env.reward import REWARDS
    from uavsearch.env.world import READINGS, as_env, bind

    t0 = time.perf_counter()
    params = make("S0", "evasive")
    env, key = bind(params), jax.random.PRNGKey(1)
    acts = jax.jit(_actions(params, a.num_envs, a.steps))(jax.random.PRNGKey(0))

    def timers(prefix: str) -> dict:
        closed = _timer(jax.jit(_rollout(params)), (key, acts), a.num_envs * a.steps)
        traced = _timer(jax.jit(lambda k, x, e: _rollout(e)(k, x)), (key, acts, env), a.num_envs * a.steps)
        return {f"{prefix}_closed": closed, f"{prefix}_traced": traced}

    def switch(outcome, p):
        env = as_env(p)
        return jax.lax.switch(env.reward_index, [REWARDS[name] for name in READINGS], outcome, env)

    timed = timers("every_reading")  # compiled before the patch below
    as_is = core.reward_of
    core.reward_of = switch
    try:
        timed.update(timers("switch"))
    finally:
        core.reward_of = as_is
    rates = interleaved(timed, a.repeats)
    med = statistics.median
    out = {k: {"env_steps_per_s": med(v)} for k, v in rates.items()}
    for mode in ("closed", "traced"):
        base = rates[f"every_reading_{mode}"]
        out[f"switch_{mode}"]["over_every_reading"] = med([x / y for x, y in zip(rates[f"switch_{mode}"], base)])
    out.update({"repeats": rates, "num_envs": a.num_envs, "steps": a.steps,
                "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"})  # fmt: skip
    emit(out, "benchmarks/reward_branches.py", None, t0, False, a.out)


if __name__ == "__main__":
    main()
