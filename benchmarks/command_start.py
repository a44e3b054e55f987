"""Wall-clock of a command run again and again from an empty compilation cache: the first call, and the later ones.

    python benchmarks/command_start.py --calls 4 --out benchmarks/results/command_start.json -- evaluate --policy pretrained:ngasac-evasive --scenario S0 --evader evasive --episodes 1000

Each call is a fresh `uavsearch` process (as a user types it) with `UAVSEARCH_JAX_CACHE` pointing at a new,
empty directory made for this run, so the first call compiles every program and the later ones read what
the cache kept. Reports each call's seconds, the median of the later calls and its ratio to the first,
and the size the cache reached. The command's output is discarded; a failing call is an error.

    python benchmarks/command_start.py --base efdf50e --calls 8 --out benchmarks/results/command_start_vs_efdf50e.json -- evaluate --policy pretrained:ngasac-evasive --scenario S0 --evader evasive --episodes 1000

With `--base REV` the same calls are made on a checkout of REV too (a worktree under /tmp, `--base-dir` to
give one; its package imported through PYTHONPATH, with a cache of its own), the two interleaved call by call
(a slow stretch of the machine then falls on both alike), and the per-call ratios new / base reported with
their median.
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


def _calls(exe: str, args: list[str], calls: int, checkouts: dict[str, pathlib.Path | None]) -> tuple[dict, dict]:
    """(seconds of each call, cache bytes) per checkout (None: this one), the checkouts' calls interleaved,
    each checkout with an empty cache of its own."""
    seconds, sizes = {k: [] for k in checkouts}, {}
    with tempfile.TemporaryDirectory(prefix="uavsearch-cache-") as root:
        envs = {}
        for name, path in checkouts.items():
            envs[name] = dict(os.environ, UAVSEARCH_JAX_CACHE=str(pathlib.Path(root) / name))
            if path is not None:
                envs[name]["PYTHONPATH"] = str(path)
        for _ in range(calls):
            for name in checkouts:
                start = time.perf_counter()
                subprocess.run([exe, *args], env=envs[name], check=True, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)  # fmt: skip
                seconds[name].append(time.perf_counter() - start)
        for name in checkouts:
            sizes[name] = _size(pathlib.Path(root) / name)
    return seconds, sizes


def _summary(seconds: list[float], cache_bytes: int) -> dict:
    later = statistics.median(seconds[1:])
    return {"first_s": seconds[0], "later_median_s": later, "later_over_first": later / seconds[0], "seconds": seconds,
            "cache_bytes": cache_bytes}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=4, help="calls of the command, the first from an empty cache")
    ap.add_argument("--base", default=None, help="also time a checkout of this commit, interleaved")
    ap.add_argument("--base-dir", default=None, help="a checkout of --base (else a worktree under /tmp)")
    ap.add_argument("--out", default=None)
    ap.add_argument("command", nargs=argparse.REMAINDER, help="the uavsearch command and its options, after --")
    a = ap.parse_args()
    args = a.command[1:] if a.command[:1] == ["--"] else a.command
    if not args or a.calls < 2:
        ap.error("give the command after -- and --calls of at least 2")
    from uavsearch.bench.checkout import base_checkout
    from uavsearch.bench.report import emit

    t0 = time.perf_counter()
    exe = str(pathlib.Path(sys.executable).with_name("uavsearch"))
    checkouts = {"this": None, **({"base": base_checkout(ROOT, a.base, a.base_dir)} if a.base else {})}
    seconds, sizes = _calls(exe, args, a.calls, checkouts)
    out = {"timed_command": "uavsearch " + " ".join(args), **_summary(seconds["this"], sizes["this"])}
    if a.base:
        ratios = [n / b for n, b in zip(seconds["this"][1:], seconds["base"][1:])]
        out.update({"base": {"commit": a.base, **_summary(seconds["base"], sizes["base"])},
                    "later_over_base_median": statistics.median(ratios), "later_over_base": ratios})  # fmt: skip
    out["machine"] = f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"
    emit(out, "benchmarks/command_start.py", None, t0, False, a.out)


if __name__ == "__main__":
    main()
