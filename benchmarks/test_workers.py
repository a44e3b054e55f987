"""Wall-clock of a test selection run serially and with pytest-xdist workers, interleaved.

    python benchmarks/test_workers.py tests/env tests/evaluation --workers 0 2 --repeats 1

Each run is a fresh `python -m pytest` process (so a fresh compilation cache, as on a clean clone);
worker count 0 is the serial run, N > 0 is `-n N --dist loadfile` as `make test` uses. The runs
alternate between the worker counts, so a machine whose speed drifts slows each alike. Prints the
median wall-clock per worker count and its ratio to the first count's; `--out` writes them as JSON.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import platform
import statistics
import subprocess
import sys
import time


def run(tests: list[str], workers: int) -> float:
    """Seconds one pytest run of `tests` took; raises if any test failed."""
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *tests]
    if workers:
        cmd += ["-n", str(workers), "--dist", "loadfile"]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {done.returncode}:\n{done.stdout[-3000:]}")
    return seconds


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("tests", nargs="+")
    ap.add_argument("--workers", type=int, nargs="+", default=[0, 2])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    times: dict[int, list[float]] = {w: [] for w in a.workers}
    for _ in range(a.repeats):
        for w in a.workers:
            times[w].append(run(a.tests, w))
            print(f"workers {w}: {times[w][-1]:.1f} s", flush=True)
    base = statistics.median(times[a.workers[0]])
    medians = {w: statistics.median(t) for w, t in times.items()}
    from uavsearch.provenance import git_commit

    result = {"tests": a.tests, "repeats": a.repeats, "commit": git_commit(),
              "machine": f"{platform.machine()}, {platform.system()}",
              "median_s": {w: round(m, 1) for w, m in medians.items()},
              "ratio_to_first": {w: round(m / base, 3) for w, m in medians.items()}}  # fmt: skip
    print(json.dumps(result, indent=2))
    if a.out:
        pathlib.Path(a.out).write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
