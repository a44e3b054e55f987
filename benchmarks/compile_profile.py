"""Where a test run's time goes: XLA compilation, tracing and lowering, in total and by program.

    python benchmarks/compile_profile.py tests/test_cli.py::test_train_then_evaluate_and_render_the_run
    python benchmarks/compile_profile.py tests/networks --top 30
    python benchmarks/compile_profile.py tests --by-file
    python benchmarks/compile_profile.py tests --by-test run init _evaluate_in

Runs pytest in this process on the given arguments with JAX's monitoring listeners attached and
prints the wall-clock, the summed duration and count of each compile event, and the programs
whose backend compilations took longest; with `--by-file`, each test file's summed test durations
(setup, call and teardown, so its module fixtures count), its trace, lowering and backend compile
seconds, and its backend compilations; with `--by-test NAME...`, every backend compilation of the
programs of those names (jit(NAME)) with the test that made it and its seconds. A persistent-cache
hit still counts as a backend compilation (JAX times the lookup under the same event), so compare
cold runs with cold runs.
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


COMPILE_EVENTS = ("/jax/core/compile/backend_compile_duration", "/jax/core/compile/jaxpr_trace_duration",
                  "/jax/core/compile/jaxpr_to_mlir_module_duration")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pytest_args", nargs="+", help="test files or node ids, and any pytest options")
    ap.add_argument("--top", type=int, default=20, help="how many programs to list")
    ap.add_argument("--by-file", action="store_true", help="also list each test file's wall-clock and compile seconds")
    ap.add_argument("--by-test", nargs="+", default=[], metavar="NAME",
                    help="list each backend compilation of jit(NAME) with its test and seconds")
    a, extra = ap.parse_known_args()
    watched = {f"jit({n})" for n in a.by_test}
    per_test = []  # (test node id, program, seconds) of the watched programs' compilations
    seconds, counts = collections.Counter(), collections.Counter()
    by_program, compiled = collections.Counter(), collections.Counter()
    file_wall, file_compile, file_programs = collections.Counter(), collections.Counter(), collections.Counter()
    current = ["(collection)"]  # the running test's node id; its file is the part before "::"

    class ByFile:  # a pytest plugin: which test file is running, and how long its tests took
        @staticmethod
        def pytest_runtest_logstart(nodeid, location):
            current[0] = nodeid

        @staticmethod
        def pytest_runtest_logreport(report):
            file_wall[report.nodeid.split("::")[0]] += report.duration

    def listen(event, duration, fun_name=None, **_):
        seconds[event] += duration
        counts[event] += 1
        test_file = current[0].split("::")[0]
        if event in COMPILE_EVENTS:
            file_compile[test_file] += duration
        if event == "/jax/core/compile/backend_compile_duration":
            file_programs[test_file] += 1
            by_program[fun_name] += duration
            compiled[fun_name] += 1
            if fun_name in watched:
                per_test.append((current[0], fun_name, duration))

    monitoring.register_event_duration_secs_listener(listen)
    t0 = time.perf_counter()
    rc = pytest.main(["-q", "-p", "no:cacheprovider", *a.pytest_args, *extra], plugins=[ByFile()])
    print(f"\nwall-clock {time.perf_counter() - t0:.1f} s (pytest exit {int(rc)})")
    print("\n| event | s | count |\n|---|---|---|")
    for event, s in seconds.most_common():
        print(f"| {event} | {s:.1f} | {counts[event]} |")
    print("\n| program | backend compile s | compilations |\n|---|---|---|")
    for name, s in by_program.most_common(a.top):
        print(f"| {name} | {s:.1f} | {compiled[name]} |")
    if a.by_file:
        print("\n| test file | wall s | trace + lower + compile s | backend compilations |\n|---|---|---|---|")
        for name, s in file_wall.most_common():
            print(f"| {name} | {s:.1f} | {file_compile[name]:.1f} | {file_programs[name]} |")
    if watched:
        print("\n| test | program | backend compile s |\n|---|---|---|")
        for test, name, s in per_test:
            print(f"| {test} | {name} | {s:.1f} |")
    return int(rc)


if __name__ == "__main__":
    raise SystemExit(main())
