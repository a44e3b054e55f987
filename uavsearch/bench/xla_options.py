"""What the SAC family's XLA options (`common/trainer.library_dots_only`) do to the environment.

Times 1024 environments stepped together on one device (random actions drawn before the clock)
jitted with XLA's defaults and with dots-only library fusions, interleaved in one process; the
medians and every repeat go into the JSON. The update's side is in update_latency.py.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import jax

from uavsearch.algorithms.common.trainer import library_dots_only
from uavsearch.bench.env_throughput import _actions, _rollout
from uavsearch.bench.report import emit, interleaved
from uavsearch.env.make import make


def run(num_envs: int = 1024, steps: int = 200, repeats: int = 7) -> dict:
    """Env-steps per second under XLA's defaults and under dots-only library fusions."""
    params = make("S0", "evasive")
    k_act, k_env = jax.random.split(jax.random.PRNGKey(0))
    actions = jax.jit(_actions(params, num_envs, steps))(k_act)
    fns = {"xla_defaults": jax.jit(_rollout(params)),
           "dots_only": jax.jit(_rollout(params), compiler_options=library_dots_only() or None)}  # fmt: skip
    for f in fns.values():
        jax.block_until_ready(f(k_env, actions))

    def timer(f):
        def rate() -> float:
            t0 = time.perf_counter()
            jax.block_until_ready(f(k_env, actions))
            return round(num_envs * steps / (time.perf_counter() - t0), 1)

        return rate

    rates = interleaved({k: timer(f) for k, f in fns.items()}, repeats)
    med = {k: statistics.median(v) for k, v in rates.items()}
    return {"env_steps_per_s_xla_defaults": med["xla_defaults"], "env_steps_per_s_dots_only": med["dots_only"],
            "slowdown_dots_only": round(med["xla_defaults"] / med["dots_only"], 2), "num_envs": num_envs,
            "steps": steps, "repeats": rates, "options": library_dots_only(),
            "machine": f"{platform.machine()}, {jax.device_count()} {jax.default_backend()} device(s)"}  # fmt: skip


def main(argv=None) -> None:
    """Command line: print the JSON (and write it to --out)."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    emit(run(repeats=a.repeats), "uavsearch.bench.xla_options", argv, t0, False, a.out)


if __name__ == "__main__":
    main()
