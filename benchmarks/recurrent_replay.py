"""What replaying MAPPO's recurrent sequences as one sequence call saves: the actor's gradient over a minibatch of
stored sequences with the torso and heads run on all steps at once and only the GRU cell scanned, against a scan
of single actor steps (torso, cell and heads inside the loop), interleaved.

    python benchmarks/recurrent_replay.py --out benchmarks/results/recurrent_replay.json

One device, S0's observations (three searchers) with the entity torso and MAPPO's default minibatch of
memory gru (10 sequences of 25 steps: 10 environments x 100 steps / 25, in 4 minibatches): the gradient of the
summed squared action means, timed `--calls` times per figure. Both forms share one set of parameters and their
outputs are checked equal first; the memoryless actor of the same torso on the same samples is timed beside
them. Reports the medians in milliseconds, the median per-round ratio stepwise/sequence (> 1: the sequence call
is faster) and sequence/feedforward (what the memory costs per gradient).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import platform
import statistics
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sequences", type=int, default=10)
    ap.add_argument("--seq-len", type=int, default=25)
    ap.add_argument("--actor", default="entity", choices=["entity", "mlp"])
    ap.add_argument("--calls", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=1")
    import jax
    import jax.numpy as jnp
    import numpy as np

    from uavsearch.algorithms.common.team import apply_actors, apply_recurrent
    from uavsearch.algorithms.mappo.train import make_actor
    from uavsearch.algorithms.registry import make_config
    from uavsearch.bench.report import emit, interleaved
    from uavsearch.env.observation import ObsLayout
    from uavsearch.networks.recurrent import Memory

    t0 = time.perf_counter()
    config = make_config("mappo", actor=a.actor, memory="gru")
    spec = config.make_env_params()
    module = make_actor(config, spec)
    n, o, length, b = spec.n_agents, ObsLayout.of(spec).size, a.seq_len, a.sequences
    keys = jax.random.split(jax.random.PRNGKey(0), 3)
    obs = jax.random.uniform(keys[0], (length, b, n, o), minval=-1.0, maxval=1.0)
    start = jax.random.uniform(keys[1], (length, b, n)) < 0.02
    memory = Memory(jax.random.normal(keys[2], (length, b, n, config.hidden)) * 0.1,
                    jnp.tanh(obs[..., :2]), start)  # fmt: skip
    params = module.init(jax.random.PRNGKey(1), obs[0, 0, 0], jax.tree.map(lambda x: x[0, 0, 0], memory))
    plain = make_actor(make_config("mappo", actor=a.actor), spec)
    plain_params = plain.init(jax.random.PRNGKey(1), obs[0, 0, 0])

    def sequence(p):
        return apply_recurrent(module, p, obs, memory, True, sequence=True)[1].mean

    def stepwise(p):
        def step(h, xs):
            o_t, prev, st = xs
            h, dist = apply_recurrent(module, p, o_t, Memory(h, prev, st), True)
            return h, dist.mean

        return jax.lax.scan(step, memory.h[0], (obs, memory.prev_action, memory.start))[1]

    if not np.allclose(np.asarray(jax.jit(sequence)(params)), np.asarray(jax.jit(stepwise)(params)), atol=1e-5):
        raise SystemExit("the two replays' outputs differ")

    def feedforward(p):
        return apply_actors(plain, p, obs, True).mean

    def grad_of(f, p=params):
        g = jax.jit(jax.grad(lambda p: jnp.sum(f(p) ** 2)))
        jax.block_until_ready(g(p))

        def ms() -> float:
            begin = time.perf_counter()
            for _ in range(a.calls):
                out = g(p)
            jax.block_until_ready(out)
            return (time.perf_counter() - begin) / a.calls * 1e3

        return ms

    timers = {"sequence": grad_of(sequence), "stepwise": grad_of(stepwise), "feedforward": grad_of(feedforward, plain_params)}
    rates = interleaved(timers, a.repeats)
    med = statistics.median
    out = {k: {"ms_per_gradient": med(v)} for k, v in rates.items()}
    out["sequence"]["stepwise_over_sequence"] = med([s / q for s, q in zip(rates["stepwise"], rates["sequence"])])
    out["sequence"]["sequence_over_feedforward"] = med([q / f for q, f in zip(rates["sequence"], rates["feedforward"])])
    out.update({"repeats": rates, "sequences": b, "seq_len": length, "searchers": n, "obs_size": o, "actor": a.actor,
                "calls": a.calls, "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"})  # fmt: skip
    emit(out, "benchmarks/recurrent_replay.py", None, t0, False, a.out)


if __name__ == "__main__":
    main()
