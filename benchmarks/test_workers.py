"""Wall-clock of a test selection run serially and with pytest-xdist workers, interleaved; with `--base REV`
the same selection on a checkout of REV too, interleaved with this one's.

    python benchmarks/test_workers.py tests/env tests/evaluation --workers 0 2 --repeats 1
    python benchmarks/test_workers.py tests --workers 2 --base 2e64fa5 --repeats 2

Each run is a fresh `python -m pytest` process (nothing compiled in memory; the persistent compilation cache
is the user's unless UAVSEARCH_JAX_CACHE names another, so a run after one at the same code mostly reads its
programs back: for a clean clone from an empty cache, see `clean_clone_suite.py`);
worker count 0 is the serial run, N > 0 is `-n N --dist loadfile` as `make test` uses. The runs
alternate between the worker counts, so a machine whose speed drifts slows each alike. Prints the
median wall-clock per worker count and its ratio to the first count's, with the command, commit and
wall-clock (`bench.report.emit`); `--out` writes them as JSON. With `--base REV`, a git worktree of REV
(removed afterwards) runs each worker count too, with this interpreter and PYTHONPATH set to the checkout
each run tests (so the subprocesses a test starts import that code), keyed "REV:N" beside "N".
"""

from __future__ import annotations

import argparse
import os
import pathlib
import platform
import statistics
import subprocess
import sys
import tempfile
import time

from uavsearch.bench.report import emit, interleaved


ROOT = pathlib.Path(__file__).resolve().parents[1]


def run(tests: list[str], workers: int, where: pathlib.Path = ROOT) -> float:
    """Seconds one pytest run of `tests` in the checkout `where` took; raises if any test failed."""
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *tests]
    if workers:
        cmd += ["-n", str(workers), "--dist", "loadfile"]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=where, env={**os.environ, "PYTHONPATH": str(where)})
    seconds = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} in {where} exited {done.returncode}:\n{done.stdout[-3000:]}")
    print(f"{where} workers {workers}: {seconds:.1f} s", flush=True)
    return seconds


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("tests", nargs="+")
    ap.add_argument("--workers", type=int, nargs="+", default=[0, 2])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--base", help="also run on a worktree of this commit, interleaved")
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    worktree = pathlib.Path(tempfile.mkdtemp(prefix="test-workers-")) / "base" if a.base else None
    if worktree is not None:
        subprocess.run(["git", "worktree", "add", "-f", "--detach", str(worktree), a.base], cwd=ROOT, check=True)
    try:
        runs = {str(w): (lambda w=w: run(a.tests, w)) for w in a.workers}
        if worktree is not None:
            runs.update({f"{a.base}:{w}": (lambda w=w: run(a.tests, w, worktree)) for w in a.workers})
        samples = interleaved(runs, a.repeats)
    finally:
        if worktree is not None:
            subprocess.run(["git", "worktree", "remove", "--force", str(worktree)], cwd=ROOT, check=False)
    medians = {w: statistics.median(t) for w, t in samples.items()}
    first = medians[str(a.workers[0])]
    result = {"tests": a.tests, "base": a.base, "machine": f"{platform.machine()}, {platform.system()}",
              "repeats": samples, "median_s": {w: round(m, 1) for w, m in medians.items()},
              "ratio_to_first": {w: round(m / first, 3) for w, m in medians.items()}}  # fmt: skip
    emit(result, "benchmarks.test_workers", argv, t0, False, a.out)


if __name__ == "__main__":
    main()
