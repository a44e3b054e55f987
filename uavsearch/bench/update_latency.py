"""Gradient-update latency of the SAC family and the cost of a full training step (collect + update).

Batch 256, 3 searchers (S0), hidden 64, Table 2 otherwise. The update figures time a scan of
`--updates` updates on a replay filled by warm-up steps; the train-step figure times a scan of
environment steps each followed by its update. Medians over `--repeats`, every repeat kept,
all variants measured in the same process, interleaved.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import jax

from uavsearch.algorithms.sac.config import SACConfig
from uavsearch.algorithms.sac.train import make_trainer
from uavsearch.bench.report import emit

WARMUP_STEPS = 300  # > batch 256: every measured step updates


def _timers(trainer, updates: int, steps: int):
    """(update timer, train-step timer) of an off-policy trainer; each returns ms per update / per step."""
    run = jax.jit(trainer.run, static_argnums=1)
    state, _ = run(trainer.init(jax.random.PRNGKey(0)), WARMUP_STEPS)

    @jax.jit
    def many_updates(state, key):
        return jax.lax.scan(lambda s, k: trainer.update(s, k), state, jax.random.split(key, updates))

    def time_updates():
        t = time.perf_counter()
        jax.block_until_ready(many_updates(state, jax.random.PRNGKey(1)))
        return (time.perf_counter() - t) / updates * 1e3

    def time_steps():
        t = time.perf_counter()
        jax.block_until_ready(run(state, steps))
        return (time.perf_counter() - t) / steps * 1e3

    time_updates(), time_steps()  # compile
    return time_updates, time_steps


def run(repeats: int = 7, updates: int = 200, steps: int = 200) -> dict:
    """Medians (ms) and the per-repeat values for ngasac, masac and ngasac's train step."""
    timers = {algo: _timers(make_trainer(SACConfig(algo=algo, buffer_size=10_000)), updates, steps)
              for algo in ("ngasac", "masac")}  # fmt: skip
    samples: dict[str, list[float]] = {"ngasac_update_ms": [], "masac_update_ms": [], "ngasac_train_step_ms": []}
    for _ in range(repeats):
        samples["ngasac_update_ms"].append(timers["ngasac"][0]())
        samples["masac_update_ms"].append(timers["masac"][0]())
        samples["ngasac_train_step_ms"].append(timers["ngasac"][1]())
    out = {k: round(statistics.median(v), 3) for k, v in samples.items()}
    out["est_minutes_5e5_steps"] = round(out["ngasac_train_step_ms"] * 5e5 / 1e3 / 60, 1)
    out["ngasac_over_masac"] = round(out["ngasac_update_ms"] / out["masac_update_ms"], 2)
    out["repeats"] = {k: [round(x, 3) for x in v] for k, v in samples.items()}
    out["meta"] = {"machine": f"{platform.machine()}, {platform.system()}, "
                   f"{jax.device_count()} {jax.default_backend()} device(s)", "jax": jax.__version__,
                   "batch_size": 256, "agents": 3, "hidden": 64}  # fmt: skip
    return out


def main(argv=None) -> None:
    """Command line of the benchmark."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--updates", type=int, default=200)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--json", action="store_true", help="print only the JSON object")
    ap.add_argument("--out", default=None, help="also write the JSON here")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    emit(run(a.repeats, a.updates, a.steps), "uavsearch.bench.update_latency", argv, t0, a.json, a.out)

if __name__ == "__main__":
    main()
