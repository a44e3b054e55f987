"""Seconds to install this checkout into a fresh virtual environment: pip byte-compiling every installed module,
`--no-compile`, `--no-compile` followed by `compileall` on every core, and uv (installed by pip, then installing
the package with `--compile-bytecode`, as `make test` and `make demo` do), interleaved, and then what importing
costs there.

    python benchmarks/install_time.py --repeats 2 --modes compile uv --out benchmarks/results/install_time_uv.json

Each install is `python3.11 -m venv DIR` and `DIR/bin/pip install -q [--no-compile] -e ".[dev,bench]"` from the
repository root (pip's download cache as the machine has it), in mode "compileall" then
`DIR/bin/python -m compileall -q -j 0 SITE-PACKAGES` (pip compiles module by module in one process; compileall
with -j 0 spreads the files over every core), followed by one `pytest --collect-only` in that
environment, which imports every test module and what they import: without pip's bytecode, every import compiles
its modules from source, and where PYTHONDONTWRITEBYTECODE is set (as on the machine this was measured on) it does
so again in every process, so the saving at install time is paid back by every worker and subprocess.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

from uavsearch.bench.report import emit, interleaved

ROOT = pathlib.Path(__file__).resolve().parents[1]
MODES = {"compile": [], "no-compile": ["--no-compile"], "compileall": ["--no-compile"], "uv": []}
UV = ["pip", "install", "-q", "--compile-bytecode"]  # uv's pip interface; it compiles on every core


def _timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True)
    return time.perf_counter() - t0


def install(mode: str, collections: dict[str, list[float]]) -> float:
    """Seconds of one fresh install in `mode`; appends the seconds of a collection there to collections[mode]."""
    where = pathlib.Path(tempfile.mkdtemp(prefix="install-time-"))
    try:
        subprocess.run([sys.executable, "-m", "venv", str(where)], check=True)
        if mode == "uv":  # as the Makefile: uv installed by pip, then the package by uv
            seconds = _timed([str(where / "bin" / "pip"), "install", "-q", "uv"])
            python = ["--python", str(where / "bin" / "python")]
            seconds += _timed([str(where / "bin" / "uv"), *UV, *python, "-e", ".[dev,bench]"])
        else:
            seconds = _timed([str(where / "bin" / "pip"), "install", "-q", *MODES[mode], "-e", ".[dev,bench]"])
        if mode == "compileall":
            site = next((where / "lib").glob("python*/site-packages"))
            seconds += _timed([str(where / "bin" / "python"), "-m", "compileall", "-q", "-j", "0", str(site)])
        collect = [str(where / "bin" / "python"), "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider"]
        collections.setdefault(mode, []).append(_timed(collect))
        print(f"{mode}: install {seconds:.1f} s, a collection {collections[mode][-1]:.1f} s", flush=True)
        return seconds
    finally:
        shutil.rmtree(where, ignore_errors=True)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--modes", nargs="+", choices=list(MODES), default=list(MODES))
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    t0, collections = time.perf_counter(), {}
    samples = interleaved({m: (lambda m=m: install(m, collections)) for m in a.modes}, a.repeats)
    medians = {m: statistics.median(t) for m, t in samples.items()}
    result = {"machine": f"{platform.machine()}, {platform.system()}, {platform.python_version()}",
              "pythondontwritebytecode": os.environ.get("PYTHONDONTWRITEBYTECODE", ""), "repeats": samples,
              "median_s": {m: round(s, 1) for m, s in medians.items()},
              "ratio_to_first": {m: round(s / medians[a.modes[0]], 3) for m, s in medians.items()},
              "collection_s": collections,
              "collection_median_s": {m: round(statistics.median(t), 1) for m, t in collections.items()}}  # fmt: skip
    emit(result, "benchmarks.install_time", argv, t0, False, a.out)


if __name__ == "__main__":
    main()
