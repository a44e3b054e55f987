"""What moving the entity torso's key and value projections to the query's side saves: the torso's gradient as
it is against the direct form (every teammate token projected to its key and value), interleaved.

    python benchmarks/entity_torso.py --out benchmarks/results/entity_torso.json

One device, the family's observations (six searcher slots, five teammate blocks each) of `--batch` team
transitions, as an NGASAC update reads them: the gradient of the torso's summed squared output over every
searcher's observation, timed `--calls` times per figure. Both forms share one set of parameters and their
outputs are checked equal first. Reports the medians in milliseconds and the median per-round ratio
direct/now (> 1: today's torso is faster), and the MLP torso's beside them.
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
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--calls", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=1")
    import flax.linen as nn
    import jax
    import jax.numpy as jnp
    import numpy as np

    from uavsearch.algorithms.registry import make_config
    from uavsearch.bench.report import emit, interleaved
    from uavsearch.env.observation import TEAMMATE, ObsLayout, self_layout
    from uavsearch.networks.entity import EntityTorso, entity_torso, masked_softmax
    from uavsearch.networks.mlp import MLP

    class Direct(EntityTorso):
        """The torso with every teammate token projected to its key and value (the parameters are the same)."""

        @nn.compact
        def __call__(self, obs):
            own_width = self_layout(self.radar_rays).size
            j = (obs.shape[-1] - own_width - self.tail) // TEAMMATE.size
            mates = obs[..., own_width : own_width + j * TEAMMATE.size].reshape(obs.shape[:-1] + (j, TEAMMATE.size))
            own = jnp.concatenate([obs[..., :own_width], obs[..., own_width + j * TEAMMATE.size :]], -1)
            present = jnp.any(mates != 0.0, -1)
            w, h = self.hidden, self.heads
            me = nn.LayerNorm(name="own_norm")(nn.relu(nn.Dense(w, name="own_embed")(own)))
            them = nn.LayerNorm(name="mate_norm")(nn.relu(nn.Dense(w, name="mate_embed")(mates)))
            q = nn.Dense(w, name="query")(me).reshape(me.shape[:-1] + (h, w // h))
            k = nn.Dense(w, name="key")(them).reshape(them.shape[:-1] + (h, w // h))
            v = nn.Dense(w, name="value")(them).reshape(them.shape[:-1] + (h, w // h))
            logits = jnp.einsum("...hd,...jhd->...hj", q, k) / jnp.sqrt(w // h)
            weights = masked_softmax(logits, present[..., None, :])
            pooled = jnp.einsum("...hj,...jhd->...hd", weights, v).reshape(me.shape)
            return MLP((self.hidden,) * self.layers)((me, pooled))

    t0 = time.perf_counter()
    spec = make_config("ngasac", scenario="family:train", actor="entity").make_env_params()
    o = ObsLayout.of(spec).size
    obs = jax.random.uniform(jax.random.PRNGKey(0), (a.batch, spec.n_agents, o), minval=-1.0, maxval=1.0)
    now = entity_torso(spec, 64)
    direct = Direct(now.radar_rays, now.tail, hidden=now.hidden)
    params = now.init(jax.random.PRNGKey(1), obs[0, 0])
    params = jax.tree.map(lambda x: x + 0.1 * jax.random.normal(jax.random.PRNGKey(2), x.shape), params)
    mlp = MLP((64, 64))
    mlp_params = mlp.init(jax.random.PRNGKey(1), obs[0, 0])
    if not np.allclose(np.asarray(jax.jit(now.apply)(params, obs)), np.asarray(jax.jit(direct.apply)(params, obs)),
                       rtol=2e-4, atol=2e-5):  # fmt: skip
        raise SystemExit("the two torsos' outputs differ")

    def grad_of(module, p):
        f = jax.jit(jax.grad(lambda p, x: jnp.sum(module.apply(p, x) ** 2)))
        jax.block_until_ready(f(p, obs))

        def ms() -> float:
            start = time.perf_counter()
            for _ in range(a.calls):
                out = f(p, obs)
            jax.block_until_ready(out)
            return (time.perf_counter() - start) / a.calls * 1e3

        return ms

    timers = {"now": grad_of(now, params), "direct": grad_of(direct, params), "mlp": grad_of(mlp, mlp_params)}
    rates = interleaved(timers, a.repeats)
    med = statistics.median
    out = {k: {"ms_per_gradient": med(v)} for k, v in rates.items()}
    out["now"]["direct_over_now"] = med([d / n for d, n in zip(rates["direct"], rates["now"])])
    out["now"]["now_over_mlp"] = med([n / m for n, m in zip(rates["now"], rates["mlp"])])
    out.update({"repeats": rates, "batch": a.batch, "searchers": spec.n_agents, "obs_size": o, "calls": a.calls,
                "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"})  # fmt: skip
    emit(out, "benchmarks/entity_torso.py", None, t0, False, a.out)


if __name__ == "__main__":
    main()
