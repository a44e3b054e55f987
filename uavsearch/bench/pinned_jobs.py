"""Trainings pinned to one core each, run side by side, against one training on every core: the
measurement behind `uavsearch reproduce --jobs`.

Worker processes each build one trainer's training step (S0, evasive, Table 2 otherwise; NGASAC by
default), pin themselves to their cores before JAX starts, fill the replay past a batch as the
update-latency benchmark does (`update_latency.filled_run`) and compile once. Then, round after
round, the worker on every core times `--steps` training steps alone, and the pinned workers (one
per core) time theirs at the same moment. A round's throughput is the environment steps per second
summed over the workers that ran; medians over `--repeats` rounds, every round kept, all in this one
session, interleaved.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import time

from uavsearch.bench.report import emit

def worker(algo: str, cores: list[int], steps: int) -> None:
    """Pin to `cores`, compile the training step, print "ready", then per line read time `steps`
    steps and print the seconds they took."""
    os.sched_setaffinity(0, cores)
    import jax

    from uavsearch.algorithms.registry import TRAINERS, make_config
    from uavsearch.bench.update_latency import filled_run

    run, state = filled_run(TRAINERS[algo][1](make_config(algo)))
    jax.block_until_ready(run(state, steps))  # compile
    print("ready", flush=True)
    for _ in sys.stdin:
        t = time.perf_counter()
        jax.block_until_ready(run(state, steps))
        print(time.perf_counter() - t, flush=True)


def _start(algo: str, cores: list[int], steps: int) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "uavsearch.bench.pinned_jobs", "--worker", ",".join(map(str, cores)),
           "--algo", algo, "--steps", str(steps)]  # fmt: skip
    p = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    if p.stdout.readline().strip() != "ready":
        raise RuntimeError(f"worker on cores {cores} did not start: exit code {p.wait()}")
    return p


def _time(workers: list[subprocess.Popen], steps: int) -> float:
    """Steps per second summed over `workers`, all started at once."""
    for p in workers:
        p.stdin.write("go\n")
        p.stdin.flush()
    return round(sum(steps / float(p.stdout.readline()) for p in workers), 1)


def run(algo: str = "ngasac", steps: int = 2000, repeats: int = 5) -> dict:
    """Steps per second of one training on every core and of one pinned training per core together."""
    cores = sorted(os.sched_getaffinity(0))
    every = _start(algo, cores, steps)
    pinned = [_start(algo, [c], steps) for c in cores]
    try:
        rounds = {"one_on_every_core": [], "one_per_core": []}
        for _ in range(repeats):
            rounds["one_on_every_core"].append(_time([every], steps))
            rounds["one_per_core"].append(_time(pinned, steps))
    finally:
        for p in [every, *pinned]:
            p.stdin.close()
            p.wait()
    med = {k: statistics.median(v) for k, v in rounds.items()}
    return {"algo": algo, "cores": cores, "steps_per_s_one_on_every_core": med["one_on_every_core"],
            "steps_per_s_one_per_core": med["one_per_core"],
            "throughput_ratio": round(med["one_per_core"] / med["one_on_every_core"], 2),
            "steps": steps, "repeats": rounds, "machine": f"{platform.machine()}, {len(cores)} cores"}  # fmt: skip


def main(argv=None) -> None:
    """Command line: print the JSON (and write it to --out)."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--algo", default="ngasac")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=None)
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker is not None:
        return worker(a.algo, [int(c) for c in a.worker.split(",")], a.steps)
    t0 = time.perf_counter()
    emit(run(a.algo, a.steps, a.repeats), "uavsearch.bench.pinned_jobs", argv, t0, False, a.out)


if __name__ == "__main__":
    main()
