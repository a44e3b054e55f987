"""Compile seconds of the trainers' `init` with jax.random's Threefry lowered as JAX does on the CPU (a rolled
loop) and as the package lowers it (`rng.unroll_jax_threefry`: the rounds written out), in fresh processes.

    python benchmarks/threefry_lowering.py --algos ngasac mappo maddpg --rounds 3 --out benchmarks/results/threefry_lowering.json

Each round starts one process per lowering, in turn, with the persistent cache off; each compiles `init` of
every algorithm's tiny test config (tests/helpers.py), times the backend compilation, runs it and hashes
its state. Reports the medians per algorithm and lowering, the median per-round ratio, and whether the two
lowerings gave the same state bits. The "rolled" process puts back JAX's own CPU rule, a private name of
jax._src (this benchmark's only use of it).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
MODES = ("rolled", "unrolled")


def child(mode: str, algos: list[str]) -> None:
    """Print {algo: [compile seconds, state digest]} for one lowering."""
    import hashlib

    import jax
    import numpy as np

    import uavsearch.rng  # noqa: F401  registers the unrolled rounds

    if mode == "rolled":
        from jax._src.random import threefry2x32 as jax_threefry
        from jax.interpreters import mlir

        mlir.register_lowering(jax_threefry.threefry2x32_p, jax_threefry._threefry2x32_cpu_lowering_rule, platform="cpu")
    from tests.helpers import tiny_trainer

    out = {}
    for algo in algos:
        trainer = tiny_trainer(algo)
        lowered = jax.jit(trainer.init).lower(jax.random.PRNGKey(0))
        t0 = time.perf_counter()
        compiled = lowered.compile()
        seconds = time.perf_counter() - t0
        state = compiled(jax.random.PRNGKey(0))
        digest = hashlib.sha256(b"".join(np.asarray(x).tobytes() for x in jax.tree.leaves(state))).hexdigest()
        out[algo] = [seconds, digest]
    print(json.dumps(out))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--algos", nargs="+", default=["ngasac", "mappo", "maddpg"])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--out")
    ap.add_argument("--child", choices=MODES, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        return child(a.child, a.algos)
    sys.path.insert(0, str(ROOT))
    from uavsearch.bench.report import emit

    t0 = time.perf_counter()
    env = dict(os.environ, UAVSEARCH_JAX_CACHE="off", PYTHONPATH=str(ROOT))
    env.pop("JAX_COMPILATION_CACHE_DIR", None)
    runs = {m: [] for m in MODES}
    for _ in range(a.rounds):
        for m in MODES:
            done = subprocess.run([sys.executable, __file__, "--child", m, "--algos", *a.algos], cwd=ROOT, env=env,
                                  capture_output=True, text=True, check=True)  # fmt: skip
            runs[m].append(json.loads(done.stdout.strip().splitlines()[-1]))
    med = statistics.median
    result = {
        "compile_s": {m: {algo: med(r[algo][0] for r in runs[m]) for algo in a.algos} for m in MODES},
        "unrolled_over_rolled": {algo: med(u[algo][0] / r[algo][0] for u, r in zip(runs["unrolled"], runs["rolled"]))
                                 for algo in a.algos},
        "same_bits": all(len({r[algo][1] for m in MODES for r in runs[m]}) == 1 for algo in a.algos),
        "rounds": a.rounds, "runs": runs,
        "machine": f"{os.uname().machine}, {os.cpu_count()} cores",
    }  # fmt: skip
    emit(result, "benchmarks/threefry_lowering.py", None, t0, False, a.out)


if __name__ == "__main__":
    main()
