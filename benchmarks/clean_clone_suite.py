"""`make test` on a clean clone, as CI runs it, from an empty compilation cache and then from the one it left.

    python benchmarks/clean_clone_suite.py --out benchmarks/results/clean_clone_suite.json

Clones this checkout's HEAD into a temporary directory (committed code only: what CI tests), makes its
`.venv` there from nothing and runs `make test` with `UAVSEARCH_JAX_CACHE` pointing at a cache directory
made for the run ("cold": every program compiled, what a fresh machine sees). With `--warm` (the default)
the same command runs again in a second clean clone with the cache the cold run left ("warm": what a later
run at the same code sees, and what CI sees after a run at that code). Each run's wall-clock, pytest's own
summary line and its slowest tests (`--durations`) are reported, with the commit, the machine and the host
key the programs were compiled for. Other work on the machine slows the figures: pause it first.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import platform
import re
import subprocess
import tempfile
import time

from uavsearch.bench.report import emit

ROOT = pathlib.Path(__file__).resolve().parents[1]
SUMMARY = re.compile(r"^=*\s*(\d+ passed.*) in ([\d.]+)s", re.M)
DURATION = re.compile(r"^([\d.]+)s (call|setup|teardown)\s+(\S+)", re.M)


def make_test(workdir: pathlib.Path, cache: pathlib.Path, slowest: int) -> dict:
    """Clone HEAD into workdir, run `make test` there with `cache` as the compilation cache; its figures."""
    subprocess.run(["git", "clone", "-q", "--no-hardlinks", str(ROOT), str(workdir)], check=True)
    env = {**os.environ, "UAVSEARCH_JAX_CACHE": str(cache), "PYTEST_ADDOPTS": f"--durations={slowest}"}
    env.pop("VIRTUAL_ENV", None)
    t0 = time.perf_counter()
    done = subprocess.run(["make", "test"], cwd=workdir, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    out = done.stdout + done.stderr
    if done.returncode != 0:
        raise RuntimeError(f"make test in {workdir} exited {done.returncode}:\n{out[-3000:]}")
    summary = SUMMARY.search(out)
    print(f"make test: {seconds:.1f} s ({summary.group(1) if summary else 'no summary'})", flush=True)
    return {"make_test_s": round(seconds, 1), "pytest_s": float(summary.group(2)) if summary else None,
            "pytest_summary": summary.group(1) if summary else None,
            "slowest": [{"s": float(s), "phase": p, "test": t} for s, p, t in DURATION.findall(out)]}  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--warm", action=argparse.BooleanOptionalAction, default=True,
                    help="also run again from the cache the cold run left")  # fmt: skip
    ap.add_argument("--slowest", type=int, default=20, help="how many of the slowest tests to keep")
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    from uavsearch.compiled import host_key

    t0 = time.perf_counter()
    tested = subprocess.check_output(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, text=True).strip()
    with tempfile.TemporaryDirectory(prefix="clean-clone-") as tmp:
        base = pathlib.Path(tmp)
        runs = {"cold": make_test(base / "cold", base / "cache", a.slowest)}
        if a.warm:
            runs["warm"] = make_test(base / "warm", base / "cache", a.slowest)
    result = {"tested_commit": tested, "runs": runs, "machine": f"{platform.machine()}, {os.cpu_count()} cores", "host_key": host_key()}
    emit(result, "benchmarks.clean_clone_suite", argv, t0, False, a.out)


if __name__ == "__main__":
    main()
