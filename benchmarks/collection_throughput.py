"""Off-policy training steps per second under several collection settings (environments x updates per step).

    python benchmarks/collection_throughput.py --algo ngasac --settings 1x1 4x1 8x1 8x2 --train-steps 2000 --out benchmarks/results/collection_throughput.json

The algorithm's default config on S0 (evasive) with `num_envs` x `updates_per_step` set as each setting
says: its run loop (`trainer.jit_run`, as `uavsearch train` runs it) compiled and warmed by one call from a
state whose replay already holds one batch (so every timed call updates), then timed interleaved, one call
of `--train-steps` environment steps per setting and round. Reports the medians in environment steps per
second, the median of the per-round ratios to the first setting, and the minutes that 5e5 steps would take
at each median (the training loop alone: no evaluation, no checkpoints).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import pathlib
import platform
import statistics
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))


def _setting(text: str) -> tuple[int, int]:
    """'ExU' -> (environments, updates per collection step)."""
    envs, _, updates = text.partition("x")
    return int(envs), int(updates)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--algo", default="ngasac")
    ap.add_argument("--settings", nargs="+", default=["1x1", "4x1", "8x1", "8x2"], help="ENVSxUPDATES per collection step")
    ap.add_argument("--train-steps", type=int, default=2000, help="environment steps per call (a multiple of every ENVS)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    from uavsearch.algorithms.registry import TRAINERS
    from uavsearch.bench.report import emit, interleaved, run_loop_timer

    t0, n = time.perf_counter(), a.train_steps
    cls, make_trainer = TRAINERS[a.algo]
    timers = {}
    for text in a.settings:
        envs, updates = _setting(text)
        config = dataclasses.replace(cls(algo=a.algo, scenario="S0", evader="evasive"), num_envs=envs,
                                     updates_per_step=updates)  # fmt: skip
        fill = -(-config.batch_size // envs) * envs  # the steps that store one batch: every later call updates
        timers[text] = run_loop_timer(make_trainer(config), n, warm=(fill, n))
    rates = interleaved(timers, a.repeats)
    med, first = statistics.median, a.settings[0]
    out = {"algo": a.algo, "settings": {}}
    for text, r in rates.items():
        envs, updates = _setting(text)
        out["settings"][text] = {"num_envs": envs, "updates_per_step": updates, "steps_per_s": med(r),
                                 f"over_{first}": med([x / y for x, y in zip(r, rates[first])]),
                                 "minutes_per_5e5_steps": 5e5 / med(r) / 60, "repeats": r}  # fmt: skip
    out.update({"train_steps": n, "repeats": a.repeats,
                "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"})  # fmt: skip
    emit(out, "benchmarks/collection_throughput.py", None, t0, False, a.out)


if __name__ == "__main__":
    main()
