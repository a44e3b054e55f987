"""Milliseconds of one NGASAC gradient update at several minibatch sizes, interleaved in one process.

    python benchmarks/update_batch.py --batch-sizes 256 512 1024 --out benchmarks/results/update_batch.json

Each size's update is timed by `uavsearch.bench.update_latency.update_timer`, as that benchmark times it (a jitted scan of `--updates`
updates on a replay filled by warm-up steps, the trainer's compiler options, S0, Table 2 otherwise). If an
update cost the same at any batch, the machine would be idle most of each update, and K seeds vmapped into
one program (a K-fold batch for every kernel) or a larger batch with fewer updates would come almost free;
the milliseconds growing with the batch say how far from that the CPU is.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch-sizes", type=int, nargs="+", default=[256, 512, 1024])
    ap.add_argument("--updates", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    from uavsearch.algorithms.sac.config import SACConfig
    from uavsearch.algorithms.sac.train import make_trainer
    from uavsearch.bench.report import emit, interleaved
    from uavsearch.bench.update_latency import update_timer

    t0 = time.perf_counter()
    timers = {str(b): update_timer(make_trainer(SACConfig(buffer_size=10_000, batch_size=b)), a.updates)
              for b in a.batch_sizes}
    samples = interleaved(timers, a.repeats)
    first = str(a.batch_sizes[0])
    out = {"update_ms": {b: statistics.median(s) for b, s in samples.items()},
           f"over_{first}": {b: statistics.median([x / y for x, y in zip(s, samples[first])]) for b, s in samples.items()},
           "repeats": samples, "updates": a.updates, "algo": "ngasac", "scenario": "S0",
           "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"}  # fmt: skip
    emit(out, "benchmarks/update_batch.py", None, t0, False, a.out)


if __name__ == "__main__":
    main()
