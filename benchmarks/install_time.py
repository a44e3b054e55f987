"""Seconds to install this checkout into a fresh virtual environment, as `make test` and `make demo` do, with pip
byte-compiling every installed module and with `--no-compile` (bytecode then written on first import), interleaved.

    python benchmarks/install_time.py --repeats 2 --out benchmarks/results/install_time.json

Each install is `python3.11 -m venv DIR` and `DIR/bin/pip install -q [--no-compile] -e ".[dev,bench]"` from the
repository root (pip's download cache as the machine has it). After each `--no-compile` install, the seconds of a
first and a second `pytest --collect-only` in that environment (which imports every test module and what they
import) give what the first import pays for the bytecode pip did not write.
"""

from __future__ import annotations

import argparse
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
MODES = {"compile": [], "no-compile": ["--no-compile"]}


def _timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True)
    return time.perf_counter() - t0


def install(mode: str, first_imports: list[float]) -> float:
    """Seconds of one fresh install in `mode`; for no-compile, appends the first collection's extra seconds."""
    where = pathlib.Path(tempfile.mkdtemp(prefix="install-time-"))
    try:
        subprocess.run([sys.executable, "-m", "venv", str(where)], check=True)
        seconds = _timed([str(where / "bin" / "pip"), "install", "-q", *MODES[mode], "-e", ".[dev,bench]"])
        if mode == "no-compile":
            collect = [str(where / "bin" / "python"), "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider"]
            first_imports.append(_timed(collect) - _timed(collect))
        print(f"{mode}: {seconds:.1f} s", flush=True)
        return seconds
    finally:
        shutil.rmtree(where, ignore_errors=True)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    t0, first_imports = time.perf_counter(), []
    samples = interleaved({m: (lambda m=m: install(m, first_imports)) for m in MODES}, a.repeats)
    medians = {m: statistics.median(t) for m, t in samples.items()}
    result = {"machine": f"{platform.machine()}, {platform.system()}, {platform.python_version()}", "repeats": samples,
              "median_s": {m: round(s, 1) for m, s in medians.items()},
              "ratio_to_compile": {m: round(s / medians["compile"], 3) for m, s in medians.items()},
              "first_collection_extra_s": [round(s, 1) for s in first_imports]}  # fmt: skip
    emit(result, "benchmarks.install_time", argv, t0, False, a.out)


if __name__ == "__main__":
    main()
