"""Training steps per second of K seeds in one vmapped program against the same K seeds one after another.

    python benchmarks/seeds_throughput.py --algos mappo ngasac --train-steps 10000 1000 --out benchmarks/results/seeds_throughput.json

Each algorithm's default config on S0 (evasive): its run loop (`trainer.jit_run`, as `uavsearch train` runs
one seed) and its vmap over K stacked states (`trainer.jit_many`, as `uavsearch train --num-seeds K` and
`runner.train_runs` run them), both compiled and warmed by one call, then timed interleaved: one call of
the group over `--train-steps` environment steps per run, and K solo calls of as many steps one after
another. Reports the medians in environment steps per second (all K runs' steps) and the median of the
per-round ratios group/sequential.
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
    ap.add_argument("--algos", nargs="+", default=["mappo", "ngasac"])
    ap.add_argument("--train-steps", nargs="+", type=int, default=[10000, 1000], help="steps per run and call, per algo")
    ap.add_argument("--num-seeds", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    if len(a.train_steps) != len(a.algos):
        ap.error(f"--train-steps needs one count per algorithm ({len(a.algos)}), got {len(a.train_steps)}")
    import jax
    import jax.numpy as jnp

    from uavsearch.algorithms.common.trainer import jit_many, jit_run
    from uavsearch.algorithms.registry import TRAINERS
    from uavsearch.bench.report import emit, interleaved

    t0, k = time.perf_counter(), a.num_seeds
    timers = {}
    for algo, n in zip(a.algos, a.train_steps):
        cls, make_trainer = TRAINERS[algo]
        trainer = make_trainer(cls(algo=algo, scenario="S0", evader="evasive"))
        solo, many = jit_run(trainer, donate=True), jit_many(trainer)
        states = [trainer.init(jax.random.PRNGKey(s)) for s in range(k)]
        box = {"solo": [jax.block_until_ready(solo(jax.tree.map(jnp.copy, s), n)[0]) for s in states],
               "group": jax.block_until_ready(many(jax.tree.map(lambda *x: jnp.stack(x), *states), n)[0])}

        def sequential(solo=solo, n=n, box=box):
            start = time.perf_counter()
            box["solo"] = [jax.block_until_ready(solo(s, n)[0]) for s in box["solo"]]
            return k * n / (time.perf_counter() - start)

        def group(many=many, n=n, box=box):
            start = time.perf_counter()
            box["group"] = jax.block_until_ready(many(box["group"], n)[0])
            return k * n / (time.perf_counter() - start)

        timers[f"{algo}_sequential"], timers[f"{algo}_group"] = sequential, group
    rates = interleaved(timers, a.repeats)
    med = statistics.median
    out = {"algos": {}}
    for algo in a.algos:
        seq, grp = rates[f"{algo}_sequential"], rates[f"{algo}_group"]
        out["algos"][algo] = {"sequential_steps_per_s": med(seq), "group_steps_per_s": med(grp),
                              "group_over_sequential": med([g / s for g, s in zip(grp, seq)]),
                              "repeats": {"sequential": seq, "group": grp}}  # fmt: skip
    out.update({"num_seeds": k, "train_steps": dict(zip(a.algos, a.train_steps)), "repeats": a.repeats,
                "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"})  # fmt: skip
    emit(out, "benchmarks/seeds_throughput.py", None, t0, False, a.out)


if __name__ == "__main__":
    main()
