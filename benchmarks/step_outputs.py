"""What picking the observations after an auto-reset saves: `env.step` as it is against the step that
computes the observation, global state and graph again from the picked state (its form before), interleaved.

    python benchmarks/step_outputs.py --out benchmarks/results/step_outputs.json

One device, `--num-envs` S0 environments (evasive) 40 random steps into their episodes, one vmapped step
timed `--calls` times per figure: with every output in use (what a learner reads: the final observations
at a reset too) and with only the observations, rewards and states (what `bench env` checksums). Reports
the medians in microseconds per step and the median per-round ratio old/new (> 1: the new step is faster);
both steps' outputs are checked equal first (the observations within one float32 ulp).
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
    ap.add_argument("--num-envs", type=int, default=512)
    ap.add_argument("--calls", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=21)
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=1")
    import jax
    import jax.numpy as jnp
    import numpy as np

    from uavsearch import rng
    from uavsearch.bench.report import emit, interleaved
    from uavsearch.env import core
    from uavsearch.env.batched import random_actions
    from uavsearch.env.make import make
    from uavsearch.env.observation import global_state, graph_inputs, observations
    from uavsearch.env.world import bind

    def former_step(key, state, actions, env):
        """The step as it was: every observation computed again from the picked state."""
        k_step, k_reset = rng.split(key)
        obs, new_state, reward, terminated, truncated, info = core.step_env(k_step, state, actions, env)
        done = terminated | truncated
        _, state_reset = core.reset(k_reset, env)
        info = dict(info, final_obs=obs, final_global_state=info["global_state"], final_graph=info["graph"],
                    final_state=new_state)  # fmt: skip
        out = jax.tree.map(lambda r, s: jnp.where(done, r, s), state_reset, new_state)
        info["global_state"], info["graph"] = global_state(out, env), graph_inputs(out, env)
        return observations(out, env), out, reward, terminated, truncated, info

    t0 = time.perf_counter()
    env, e = bind(make("S0", "evasive")), a.num_envs
    keys = jax.random.split(jax.random.PRNGKey(0), e)
    batched = jax.jit(jax.vmap(core.step, in_axes=(0, 0, 0, None)))
    state = jax.vmap(core.reset, in_axes=(0, None))(keys, env)[1]
    for i in range(40):
        state = batched(jax.random.split(jax.random.PRNGKey(100 + i), e), state, random_actions(jax.random.PRNGKey(i), e, env, 0.3), env)[1]
    args = (keys, state, random_actions(jax.random.PRNGKey(7), e, env, 0.3), env)
    fns = {}
    for name, fn in (("new", core.step), ("old", former_step)):
        fns[f"{name}_all"] = jax.jit(jax.vmap(fn, in_axes=(0, 0, 0, None)))
        fns[f"{name}_obs_reward"] = jax.jit(jax.vmap(lambda *x, fn=fn: (lambda o: o[:3])(fn(*x)), in_axes=(0, 0, 0, None)))
    new, old = fns["new_all"](*args), fns["old_all"](*args)
    for x, y in zip(jax.tree.leaves(new), jax.tree.leaves(old)):
        if not np.allclose(np.asarray(x), np.asarray(y), rtol=0, atol=1.2e-7):
            raise SystemExit("the two steps' outputs differ beyond one float32 ulp")

    def timer(fn):
        jax.block_until_ready(fn(*args))

        def us() -> float:
            start = time.perf_counter()
            for _ in range(a.calls):
                out = fn(*args)
            jax.block_until_ready(out)
            return (time.perf_counter() - start) / a.calls * 1e6

        return us

    rates = interleaved({k: timer(f) for k, f in fns.items()}, a.repeats)
    med = statistics.median
    out = {k: {"us_per_step": med(v)} for k, v in rates.items()}
    for mode in ("all", "obs_reward"):
        out[f"new_{mode}"]["old_over_new"] = med([o / n for o, n in zip(rates[f"old_{mode}"], rates[f"new_{mode}"])])
    out.update({"repeats": rates, "num_envs": e, "calls": a.calls,
                "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"})  # fmt: skip
    emit(out, "benchmarks/step_outputs.py", None, t0, False, a.out)


if __name__ == "__main__":
    main()
