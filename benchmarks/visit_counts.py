"""Environment throughput with and without the visit counters, interleaved in one process.

    python benchmarks/visit_counts.py --bits 4 0 --out benchmarks/results/visit_counts.json

The coverage grid keeps bit-sliced saturating visit counts (`EnvParams.visit_count_bits` planes, 4 by
default) that no reward, observation or metric reads; `visit_count_bits=0` keeps none. Each setting is
timed as `benchmarks/env_throughput.py` times the vmapped environments (auto-resetting, random actions drawn
before the clock, split over one XLA CPU device per core, the last state returned as a training loop carries
it), the settings interleaved round by round with MPE2's simple_tag (`env_throughput.mpe2_timer`) and, with
`--jaxmarl-python` (an interpreter with `jaxmarl`, as `world_throughput.py` takes it), JaxMARL's MPE
simple_tag timed by `world_throughput.py`'s worker in the "kept" mode. Reports each setting's median and the
medians of the per-round ratios to the first setting, to MPE2 and to JaxMARL.

    python benchmarks/visit_counts.py --bits 4 0 --jaxmarl-python /tmp/jm/bin/python --out benchmarks/results/visit_counts.json

With `--train ALGO`, each setting is an algorithm's default config instead (`--train-scenario`, S0 or
family:train; `--env-set visit_count_bits=B`), its run loop (`trainer.jit_run`) timed over `--train-steps`
environment steps per call on one device, as `uavsearch train` runs it, from a state warmed by one call.

    python benchmarks/visit_counts.py --train mappo --train-scenario family:train --train-steps 16000 --repeats 5 --out benchmarks/results/visit_counts_mappo_familytrain.json
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import platform
import statistics
import sys
import time
import types

from uavsearch.bench.env_throughput import mpe2_timer, vmapped_timer  # first: it sets the device count before JAX starts
from uavsearch.bench.report import emit, interleaved, run_loop_timer
from uavsearch.env.make import make


def training_timer(algo: str, scenario: str, bits: int, steps: int):
    """A timer of `algo`'s default config on `scenario` with `visit_count_bits=bits` (`run_loop_timer`)."""
    from uavsearch.algorithms.registry import TRAINERS, make_config

    evader = None if ":" in scenario else "evasive"  # a family draws each world's evader
    config = make_config(algo, scenario=scenario, evader=evader, env_set=(f"visit_count_bits={bits}",))
    return run_loop_timer(TRAINERS[algo][1](config), steps)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bits", type=int, nargs="+", default=[4, 0], help="visit_count_bits settings; the first is the baseline")
    ap.add_argument("--scenario", default="S0")
    ap.add_argument("--evader", default="evasive")
    ap.add_argument("--num-envs", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--mpe-steps", type=int, default=10000)
    ap.add_argument("--jaxmarl-python", default=None, help="an interpreter with jaxmarl: also time its MPE simple_tag")
    ap.add_argument("--train", default=None, help="time this algorithm's training instead")
    ap.add_argument("--train-scenario", default="S0", help="S0 (evasive) or family:train")
    ap.add_argument("--train-steps", type=int, default=8000, help="environment steps per timed call")
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    import jax

    t0 = time.perf_counter()
    if a.train:
        timers = {b: training_timer(a.train, a.train_scenario, b, a.train_steps) for b in a.bits}
    else:
        base = make(a.scenario, a.evader)
        timers = {b: vmapped_timer(dataclasses.replace(base, visit_count_bits=b), a.num_envs, a.steps) for b in a.bits}
    mpe = None if a.train else mpe2_timer(a.mpe_steps)  # environment figures only
    others = {"mpe2": mpe} if mpe is not None else {}
    jaxmarl = None
    if a.jaxmarl_python and not a.train:
        sys.path.insert(0, str(pathlib.Path(__file__).parent))
        from world_throughput import ROOT, Worker

        shape = types.SimpleNamespace(num_envs=a.num_envs, steps=a.steps, scenarios=[a.scenario], algos=[])
        jaxmarl = Worker(ROOT, shape, python=a.jaxmarl_python, role="--jaxmarl-worker")
        others["jaxmarl"] = lambda: jaxmarl.rate("simple_tag kept")
    samples = interleaved({**timers, **others}, a.repeats)
    if jaxmarl is not None:
        jaxmarl.close()
    first = a.bits[0]
    ours = {b: samples[b] for b in a.bits}
    what = ({"train": a.train, "train_scenario": a.train_scenario, "train_steps": a.train_steps} if a.train else
            {"scenario": a.scenario, "evader": a.evader, "num_envs": a.num_envs, "steps": a.steps})
    result = {
        **what, "repeats": a.repeats,
        "devices": jax.local_device_count(),
        "env_steps_per_s": {str(b): statistics.median(s) for b, s in samples.items()},
        f"ratio_to_{first}_bits": {str(b): statistics.median(x / y for x, y in zip(s, samples[first]))
                                   for b, s in ours.items()},
        **{f"ratio_to_{k}": {str(b): statistics.median(x / y for x, y in zip(s, samples[k])) for b, s in ours.items()}
           for k in others},
        "repeats_env_steps_per_s": {str(b): s for b, s in samples.items()},
        "machine": f"{platform.machine()}, {jax.local_device_count()} devices",
    }  # fmt: skip
    emit(result, "benchmarks.visit_counts", argv, t0, False, a.out)


if __name__ == "__main__":
    main()
