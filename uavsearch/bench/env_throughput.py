"""Environment throughput: one env in lax.scan, many vmapped envs, and PettingZoo MPE2 simple_tag.

The vmapped figure splits the environments evenly over one XLA CPU device per core
(`--xla_force_host_platform_device_count`, set before JAX starts) and runs them with `pmap`;
the same number on a single device is reported too. Where the CPU has AVX-512, XLA is asked
for 512-bit vectors (`--xla_cpu_prefer_vector_width=512`, never slower in paired measurements),
and the vmapped figure with XLA's default width, measured in a child process, is reported
beside it so that the choice stays checked. All figures are medians over
repeats measured in the same process, and the repeats are interleaved (one of each figure per
round), so that the ratio to MPE2 compares figures taken under the same machine load. On both
sides the random actions are drawn before the clock starts (MPE2's with numpy, ours with
`jax.random` onto the devices that use them), so that the figures time the environments, not
the action sampler.
"""

from __future__ import annotations

import os
import sys

DEVICES_FLAG = f"--xla_force_host_platform_device_count={os.cpu_count() or 1}"
WIDE_FLAG = "--xla_cpu_prefer_vector_width=512"


def _has_avx512() -> bool:
    """Whether /proc/cpuinfo lists AVX-512 (False where there is no such file)."""
    try:
        with open("/proc/cpuinfo") as f:
            return " avx512f" in f.read()
    except OSError:
        return False


if "jax" not in sys.modules:  # one CPU device per core; must precede the first JAX import
    os.environ.setdefault("XLA_FLAGS", DEVICES_FLAG + (" " + WIDE_FLAG if _has_avx512() else ""))

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from uavsearch.bench.report import emit, interleaved  # noqa: E402
from uavsearch.env.batched import random_actions, rollout  # noqa: E402
from uavsearch.env.make import make  # noqa: E402


def _rollout(params):
    """A function (key, actions [T, E, N, 2]) -> (checksum, last state) of E auto-resetting envs over T steps.

    The checksum uses every step's rewards and observations, and the last state is returned as a
    training loop carries it, so nothing the step computes can be optimised away: with the checksum
    alone, XLA drops every state field that no reward or observation of the world reads.
    """

    def checksum(prev_state, out):
        obs, _, reward, *_ = out
        return jnp.sum(reward) + jnp.sum(obs)

    def run(key, actions):
        state, sums = rollout(key, params, actions, checksum, keep_state=True)
        return jnp.sum(sums), state

    return run


def _actions(params, n_envs: int, n_steps: int):
    """A function key -> [T, E, N, 2] uniform random physical actions."""
    return lambda key: jax.vmap(lambda k: random_actions(k, n_envs, params))(jax.random.split(key, n_steps))


def _timer(fn, args, steps: int) -> Callable[[], float]:
    """Compile fn on args, then return a callable that gives its env-steps per second.

    Each timed call follows an untimed one: with the repeats interleaved, a figure is otherwise
    timed right after another one or after MPE2's single-threaded loop left a core idle, and
    reads lower than back-to-back calls do.
    """
    jax.block_until_ready(fn(*args))

    def rate() -> float:
        jax.block_until_ready(fn(*args))
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        return steps / (time.perf_counter() - t0)

    return rate


def mpe2_timer(n_steps: int) -> Callable[[], float] | None:
    """A timer of MPE2 simple_tag (3 adversaries, 1 good agent, random actions), or None without MPE2."""
    try:
        from mpe2 import simple_tag_v3
    except ImportError:
        return None
    env = simple_tag_v3.parallel_env(num_good=1, num_adversaries=3, max_cycles=10**9)
    rng = np.random.default_rng(0)

    def rate() -> float:
        env.reset(seed=0)
        acts = {a: rng.integers(0, env.action_space(a).n, n_steps) for a in env.possible_agents}
        t0 = time.perf_counter()
        for t in range(n_steps):
            env.step({a: int(acts[a][t]) for a in env.agents})
        return n_steps / (time.perf_counter() - t0)

    return rate


def vmapped_timer(params, num_envs: int, steps: int) -> Callable[[], float]:
    """A timer of num_envs envs split evenly over the local devices with pmap."""
    n_dev = jax.local_device_count()
    if num_envs % n_dev:
        raise ValueError(f"num_envs={num_envs} must be a multiple of the device count {n_dev}")
    k_act, k_env = jax.random.split(jax.random.PRNGKey(0))
    sharded_args = (
        jax.random.split(k_env, n_dev),
        jax.pmap(_actions(params, num_envs // n_dev, steps))(jax.random.split(k_act, n_dev)),
    )
    return _timer(jax.pmap(_rollout(params)), sharded_args, num_envs * steps)


def _default_width_rate(scenario: str, num_envs: int, steps: int, repeats: int) -> float | None:
    """The median vmapped figure with XLA's default vector width, from a child process."""
    if WIDE_FLAG not in os.environ.get("XLA_FLAGS", ""):
        return None
    cmd = [sys.executable, "-m", "uavsearch.bench.env_throughput", "--vmapped-only", "--json",
           "--scenario", scenario, "--num-envs", str(num_envs), "--steps", str(steps), "--repeats", str(repeats)]  # fmt: skip
    env = dict(os.environ, XLA_FLAGS=os.environ["XLA_FLAGS"].replace(WIDE_FLAG, "").strip())
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])["vmapped_env_steps_per_s"]


def run(
    scenario: str = "S0",
    num_envs: int = 1024,
    steps: int = 500,
    single_steps: int = 5000,
    mpe_steps: int = 20000,
    repeats: int = 5,
) -> dict:
    """All throughput figures as one JSON-ready dict."""
    params = make(scenario, "evasive")
    key = jax.random.PRNGKey(0)
    k_act, k_env = jax.random.split(key)
    run_envs = _rollout(params)
    timers = {
        "single": _timer(jax.jit(run_envs), (k_env, jax.jit(_actions(params, 1, single_steps))(k_act)), single_steps),
        "one_device": _timer(jax.jit(run_envs), (k_env, jax.jit(_actions(params, num_envs, steps))(k_act)),
                             num_envs * steps),
        "vmapped": vmapped_timer(params, num_envs, steps),
    }  # fmt: skip
    mpe_timer = mpe2_timer(mpe_steps)
    if mpe_timer is not None:
        timers["mpe2"] = mpe_timer
    rates = interleaved(timers, repeats)
    vmapped = rates["vmapped"]
    med = statistics.median
    mpe = med(rates["mpe2"]) if "mpe2" in rates else None
    default_width = _default_width_rate(scenario, num_envs, steps, repeats)
    return {
        "scenario": scenario,
        "single_env_steps_per_s": med(rates["single"]),
        "vmapped_env_steps_per_s": med(vmapped),
        "vmapped_env_steps_per_s_one_device": med(rates["one_device"]),
        "vmapped_env_steps_per_s_default_vector_width": default_width,
        "num_envs": num_envs,
        "devices": jax.local_device_count(),
        "mpe2_env_steps_per_s": mpe,
        "ratio_vs_mpe2": None if mpe is None else med(vmapped) / mpe,
        "vmapped_repeats_env_steps_per_s": vmapped,
        "mpe2_repeats_env_steps_per_s": rates.get("mpe2"),
        "ratio_vs_mpe2_repeats": [v / m for v, m in zip(vmapped, rates["mpe2"])] if "mpe2" in rates else None,
        "repeats": repeats,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "jax": jax.__version__,
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
    }


def main(argv=None) -> None:
    """Command line: print the JSON (and write it to --out)."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenario", default="S0")
    ap.add_argument("--num-envs", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", action="store_true", help="print only the JSON object")
    ap.add_argument("--out", default=None)
    ap.add_argument("--vmapped-only", action="store_true", help="measure only the vmapped figure")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    if a.vmapped_only:
        timer = vmapped_timer(make(a.scenario, "evasive"), a.num_envs, a.steps)
        rates = interleaved({"vmapped": timer}, a.repeats)
        print(json.dumps({"vmapped_env_steps_per_s": statistics.median(rates["vmapped"]),
                          "xla_flags": os.environ.get("XLA_FLAGS", "")}))  # fmt: skip
        return
    res = run(a.scenario, a.num_envs, a.steps, repeats=a.repeats)
    emit(res, "uavsearch.bench.env_throughput", argv, t0, a.json, a.out)


if __name__ == "__main__":
    main()
