"""Gradient-update latency of the SAC family and MADDPG, the cost of a full NGASAC training step
(collect + update), MAPPO's whole training throughput (collection and updates), and the bytes one
transition takes in each off-policy replay.
Each trainer is jitted with its own compiler options (`Trainer.compiler_options`); NGASAC's
update is also timed with XLA's defaults (`ngasac_update_ms_xla_defaults`).

Batch 256, 3 searchers (S0), hidden 64, Table 2 otherwise. The update figures time a scan of
`--updates` updates on a replay filled by warm-up steps; the train-step figure times a scan of
environment steps each followed by its update; MAPPO's figure times `--mappo-iterations` of its
iterations (each 1000 environment steps and its epochs). Medians over `--repeats`, every repeat
kept, all measured in the same process, interleaved.
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import time
from functools import partial

import jax

from uavsearch.algorithms.maddpg.config import MADDPGConfig
from uavsearch.algorithms.maddpg.train import make_trainer as make_maddpg_trainer
from uavsearch.algorithms.mappo.config import MAPPOConfig
from uavsearch.algorithms.mappo.train import make_trainer as make_mappo_trainer
from uavsearch.algorithms.sac.config import SACConfig
from uavsearch.algorithms.common.trainer import jit_run
from uavsearch.algorithms.sac.train import make_trainer
from uavsearch.bench.report import emit, interleaved

WARMUP_STEPS = 300  # > batch 256: every measured step updates


def filled_run(trainer):
    """(the trainer's jitted run, a state after WARMUP_STEPS): from that state every step updates."""
    run = jit_run(trainer)
    state, _ = run(trainer.init(jax.random.PRNGKey(0)), WARMUP_STEPS)
    return run, state


def update_timer(trainer, updates: int, state=None):
    """A timer of an off-policy trainer's update, jitted with its compiler options (a scan of `updates` updates
    from `state`, by default one after WARMUP_STEPS), compiled by one call; it returns ms per update."""
    state = filled_run(trainer)[1] if state is None else state

    @partial(jax.jit, compiler_options=trainer.compiler_options or None)
    def many_updates(state, key):
        return jax.lax.scan(lambda s, k: trainer.update(s, k), state, jax.random.split(key, updates))

    def time_updates():
        t = time.perf_counter()
        jax.block_until_ready(many_updates(state, jax.random.PRNGKey(1)))
        return (time.perf_counter() - t) / updates * 1e3

    time_updates()  # compile
    return time_updates


def _timers(trainer, updates: int, steps: int):
    """(update timer, train-step timer) of an off-policy trainer, jitted with its compiler options;
    each returns ms per update / per step."""
    run, state = filled_run(trainer)

    def time_steps():
        t = time.perf_counter()
        jax.block_until_ready(run(state, steps))
        return (time.perf_counter() - t) / steps * 1e3

    time_updates = update_timer(trainer, updates, state)
    time_steps()  # compile
    return time_updates, time_steps


def replay_bytes_per_item(trainer) -> int:
    """Bytes one stored transition takes in an off-policy trainer's replay (every leaf of one item)."""
    state = jax.eval_shape(trainer.init, jax.random.PRNGKey(0))
    leaves = jax.tree.leaves(state.replay.experience)  # each [1, capacity, ...]
    return sum(x.dtype.itemsize * math.prod(x.shape[2:]) for x in leaves)


def _mappo_timer(iterations: int):
    """A timer of MAPPO's full training throughput in environment steps per second."""
    trainer = make_mappo_trainer(MAPPOConfig())
    n = iterations * trainer.config.batch_steps
    run_mappo = jax.jit(trainer.run, static_argnums=1)
    state = trainer.init(jax.random.PRNGKey(0))

    def steps_per_s():
        t = time.perf_counter()
        jax.block_until_ready(run_mappo(state, n))
        return n / (time.perf_counter() - t)

    steps_per_s()  # compile
    return steps_per_s


def run(repeats: int = 7, updates: int = 200, steps: int = 200, mappo_iterations: int = 5) -> dict:
    """Medians and the per-repeat values: ngasac, masac and maddpg updates (ms), ngasac's train step
    (ms), MAPPO's training throughput (environment steps per second)."""
    ngasac = make_trainer(SACConfig(buffer_size=10_000))
    masac = make_trainer(SACConfig(algo="masac", buffer_size=10_000))
    timers = {"ngasac": _timers(ngasac, updates, steps),
              "ngasac_xla_defaults": _timers(ngasac._replace(compiler_options=None), updates, steps),
              "masac": _timers(masac, updates, steps)}  # fmt: skip
    timers["maddpg"] = _timers(make_maddpg_trainer(MADDPGConfig(buffer_size=10_000)), updates, steps)
    mappo = _mappo_timer(mappo_iterations)
    samples = interleaved({"ngasac_update_ms": timers["ngasac"][0],
                           "ngasac_update_ms_xla_defaults": timers["ngasac_xla_defaults"][0],
                           "masac_update_ms": timers["masac"][0], "maddpg_update_ms": timers["maddpg"][0],
                           "ngasac_train_step_ms": timers["ngasac"][1], "mappo_env_steps_per_s": mappo},
                          repeats)  # fmt: skip
    out = {k: round(statistics.median(v), 3) for k, v in samples.items()}
    out["est_minutes_5e5_steps"] = round(out["ngasac_train_step_ms"] * 5e5 / 1e3 / 60, 1)
    out["ngasac_over_masac"] = round(out["ngasac_update_ms"] / out["masac_update_ms"], 2)
    out["replay_bytes_per_item"] = {"ngasac": replay_bytes_per_item(ngasac), "masac": replay_bytes_per_item(masac),
                                    "maddpg": replay_bytes_per_item(make_maddpg_trainer(MADDPGConfig(buffer_size=10_000)))}
    out["repeats"] = {k: [round(x, 3) for x in v] for k, v in samples.items()}
    out["meta"] = {"machine": f"{platform.machine()}, {platform.system()}, "
                   f"{jax.device_count()} {jax.default_backend()} device(s)", "jax": jax.__version__,
                   "batch_size": 256, "agents": 3, "hidden": 64,
                   "ngasac_compiler_options": dict(ngasac.compiler_options or {})}  # fmt: skip
    return out


def main(argv=None) -> None:
    """Command line of the benchmark."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--updates", type=int, default=200)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--mappo-iterations", type=int, default=5)
    ap.add_argument("--json", action="store_true", help="print only the JSON object")
    ap.add_argument("--out", default=None, help="also write the JSON here")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    emit(run(a.repeats, a.updates, a.steps, a.mappo_iterations), "uavsearch.bench.update_latency", argv, t0, a.json, a.out)


if __name__ == "__main__":
    main()
