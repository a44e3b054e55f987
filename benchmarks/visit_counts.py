"""Environment throughput with and without the visit counters, interleaved in one process.

    python benchmarks/visit_counts.py --bits 4 0 --out benchmarks/results/visit_counts.json

The coverage grid keeps bit-sliced saturating visit counts (`EnvParams.visit_count_bits` planes, 4 by
default) that no reward, observation or metric reads; `visit_count_bits=0` keeps none. Each setting is
timed as `benchmarks/env_throughput.py` times the vmapped environments (auto-resetting, random actions drawn
before the clock, split over one XLA CPU device per core, the last state returned as a training loop carries
it), the settings interleaved round by round. Reports each setting's median and the median of the per-round
ratios to the first setting.
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import statistics
import time

from uavsearch.bench.env_throughput import vmapped_timer  # first: it sets the device count before JAX starts
from uavsearch.bench.report import emit, interleaved
from uavsearch.env.make import make


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bits", type=int, nargs="+", default=[4, 0], help="visit_count_bits settings; the first is the baseline")
    ap.add_argument("--scenario", default="S0")
    ap.add_argument("--evader", default="evasive")
    ap.add_argument("--num-envs", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    import jax

    t0 = time.perf_counter()
    base = make(a.scenario, a.evader)
    timers = {b: vmapped_timer(dataclasses.replace(base, visit_count_bits=b), a.num_envs, a.steps) for b in a.bits}
    samples = interleaved(timers, a.repeats)
    first = a.bits[0]
    result = {
        "scenario": a.scenario, "evader": a.evader, "num_envs": a.num_envs, "steps": a.steps, "repeats": a.repeats,
        "devices": jax.local_device_count(),
        "env_steps_per_s": {str(b): statistics.median(s) for b, s in samples.items()},
        f"ratio_to_{first}_bits": {str(b): statistics.median(x / y for x, y in zip(s, samples[first]))
                                   for b, s in samples.items()},
        "repeats_env_steps_per_s": {str(b): s for b, s in samples.items()},
        "machine": f"{platform.machine()}, {jax.local_device_count()} devices",
    }  # fmt: skip
    emit(result, "benchmarks.visit_counts", argv, t0, False, a.out)


if __name__ == "__main__":
    main()
