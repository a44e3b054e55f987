"""Where a test run's time goes: XLA compilation, tracing and lowering, in total and by program.

    python benchmarks/compile_profile.py tests/test_cli.py::test_train_then_evaluate_and_render_the_run
    python benchmarks/compile_profile.py tests/networks --top 30

Runs pytest in this process on the given arguments with JAX's monitoring listeners attached and
prints the wall-clock, the summed duration and count of each compile event, and the programs
whose backend compilations took longest. A persistent-cache hit still counts as a backend
compilation (JAX times the lookup under the same event), so compare cold runs with cold runs.
JAX is imported here before the suite's conftest, so its per-run compilation cache is not in
effect: set JAX_COMPILATION_CACHE_DIR (and JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS=0) to
profile a run with one. Options this script does not know go to pytest.
"""

from __future__ import annotations

import argparse
import collections
import time

import pytest
from jax._src import monitoring


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pytest_args", nargs="+", help="test files or node ids, and any pytest options")
    ap.add_argument("--top", type=int, default=20, help="how many programs to list")
    a, extra = ap.parse_known_args()
    seconds, counts = collections.Counter(), collections.Counter()
    by_program, compiled = collections.Counter(), collections.Counter()

    def listen(event, duration, fun_name=None, **_):
        seconds[event] += duration
        counts[event] += 1
        if event == "/jax/core/compile/backend_compile_duration":
            by_program[fun_name] += duration
            compiled[fun_name] += 1

    monitoring.register_event_duration_secs_listener(listen)
    t0 = time.perf_counter()
    rc = pytest.main(["-q", "-p", "no:cacheprovider", *a.pytest_args, *extra])
    print(f"\nwall-clock {time.perf_counter() - t0:.1f} s (pytest exit {int(rc)})")
    print("\n| event | s | count |\n|---|---|---|")
    for event, s in seconds.most_common():
        print(f"| {event} | {s:.1f} | {counts[event]} |")
    print("\n| program | backend compile s | compilations |\n|---|---|---|")
    for name, s in by_program.most_common(a.top):
        print(f"| {name} | {s:.1f} | {compiled[name]} |")
    return int(rc)


if __name__ == "__main__":
    raise SystemExit(main())
