"""Wall-clock of a command run again and again from an empty compilation cache: the first call, and the later ones.

    python benchmarks/command_start.py --calls 4 --out benchmarks/results/command_start.json -- evaluate --policy pretrained:ngasac-evasive --scenario S0 --evader evasive --episodes 1000

Each call is a fresh `uavsearch` process (as a user types it) with `UAVSEARCH_JAX_CACHE` pointing at a new,
empty directory made for this run, so the first call compiles every program and the later ones read what
the cache kept. Reports each call's seconds, the median of the later calls and its ratio to the first,
and the size the cache reached. The command's output is discarded; a failing call is an error.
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

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _size(path: pathlib.Path) -> int:
    """Bytes of every file under path."""
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=4, help="calls of the command, the first from an empty cache")
    ap.add_argument("--out", default=None)
    ap.add_argument("command", nargs=argparse.REMAINDER, help="the uavsearch command and its options, after --")
    a = ap.parse_args()
    args = a.command[1:] if a.command[:1] == ["--"] else a.command
    if not args or a.calls < 2:
        ap.error("give the command after -- and --calls of at least 2")
    from uavsearch.bench.report import emit

    t0 = time.perf_counter()
    exe = str(pathlib.Path(sys.executable).with_name("uavsearch"))
    with tempfile.TemporaryDirectory(prefix="uavsearch-cache-") as cache:
        env = dict(os.environ, UAVSEARCH_JAX_CACHE=cache)
        seconds = []
        for _ in range(a.calls):
            start = time.perf_counter()
            subprocess.run([exe, *args], env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            seconds.append(time.perf_counter() - start)
        cache_bytes = _size(pathlib.Path(cache))
    later = statistics.median(seconds[1:])
    out = {"timed_command": "uavsearch " + " ".join(args), "first_s": seconds[0], "later_median_s": later,
           "later_over_first": later / seconds[0], "seconds": seconds, "cache_bytes": cache_bytes,
           "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"}  # fmt: skip
    emit(out, "benchmarks/command_start.py", None, t0, False, a.out)


if __name__ == "__main__":
    main()
