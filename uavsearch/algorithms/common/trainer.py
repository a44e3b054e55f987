"""The contract between an algorithm and the run loop, and the small pieces every trainer uses."""

from __future__ import annotations

import dataclasses
import functools
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax


class Trainer(NamedTuple):
    """What the run loop needs from an algorithm.

    init(key) -> state; run(state, n) -> (state, per-step metrics [n]) with n static;
    the state holds the world it trains in (`world`, an Env), so run and update are programs of the
    spec alone: trainers of one algorithm config share them across every world of a spec (`over_spec`);
    weights(state) -> what `policy` (a hashable weights -> Policy builder) acts with;
    update(state, key) -> (state, losses): one gradient step alone (for benchmarks).
    Metrics hold "updated" (bool per loss entry) so that the logs average real updates only.
    compiler_options: XLA options for jitting run and update ({}: XLA's defaults).
    set_weights(state, weights) -> state puts acting weights (what `weights` gives) into a state.
    """

    init: Any
    run: Any
    update: Any
    weights: Any
    policy: Any
    config: Any
    env_params: Any
    compiler_options: dict | None = None
    set_weights: Any = None
    env: Any = None  # the Env of env_params that init puts in the state (on a family, its pool of worlds [P])


def over_spec(build):
    """`make_trainer(config, env_params=None)` from `build(config, spec) -> Trainer`, whose `init(key, env)`
    puts the Env it is given into the state, and whose other functions read the world from there.

    `build` sees the config without its world (`RunConfig.without_world`) and the spec only, and is
    cached on them: every world of one spec and algorithm config gets the same functions, the same
    Python objects, so jax.jit compiles each once per process however many worlds, runs, resumes or
    evaluations use it. `init` is jitted too (the world a traced argument): run op by op, its reset and
    network inits were hundreds of small programs, each traced, lowered and looked up again in every
    process. The Trainer returned binds `init` to this config's world and holds the config and parameters
    themselves (what a run directory records), cached on its arguments too.
    """

    @functools.cache
    def core(config, spec) -> Trainer:
        t = build(config, spec)
        return t._replace(init=jax.jit(t.init))

    @functools.cache
    def make_trainer(config, env_params=None) -> Trainer:
        config = config.validate()
        env_params = env_params or config.make_env_params()
        env = training_env(config, env_params)
        t = core(config.without_world(), env.spec)
        policy = dataclasses.replace(t.policy, config=config, env_params=env_params)
        return t._replace(init=functools.partial(t.init, env=env), policy=policy, config=config,
                          env_params=env_params, env=env)  # fmt: skip

    make_trainer.__doc__ = build.__doc__
    return make_trainer


POOL_STREAM = 0xF0071  # the key of a family's training pool: every run of a config trains on the same worlds


def training_env(config, env_params):
    """The Env a config trains in: env_params bound, or on a family (scenario family:train) its pool of
    `config.world_pool` training worlds, drawn once from a fixed key and stacked [P], in the family's spec."""
    family = config.family()
    if family is None:
        from uavsearch.env.world import bind

        return bind(env_params)
    from uavsearch.env import worlds

    seeds = worlds.train_seeds(jax.random.PRNGKey(POOL_STREAM), config.world_pool)
    return worlds.draw_many(seeds, family[0], family[0].env(env_params))


def pick_worlds(pool, idx: jax.Array):
    """The worlds idx [E] of a pool [P] (`training_env` on a family), stacked [E]."""
    return jax.tree.map(lambda x: x[idx], pool)


def pooled_reset(key: jax.Array, pool, e: int):
    """(obs [E, N, O], states [E], the picked worlds' indices [E], those worlds [E]): E fresh episodes, each in a
    world of the pool picked at random."""
    from uavsearch.env.core import reset

    k_pick, k_env = jax.random.split(key)
    idx = jax.random.randint(k_pick, (e,), 0, jax.tree.leaves(pool)[0].shape[0])
    envs = pick_worlds(pool, idx)
    obs, env_state = jax.vmap(reset)(jax.random.split(k_env, e), envs)
    return obs, env_state, idx, envs


LEARNABILITY_RATE, LEARNABILITY_FLOOR = 0.1, 0.01  # the success average's step, and every world's least weight


def learnability_weights(success: jax.Array) -> jax.Array:
    """[P] the draw weights of the pooled worlds from their recent success p: p (1 - p), highest where a world is
    solved half the time, plus a floor so that no world is never drawn again."""
    return success * (1.0 - success) + LEARNABILITY_FLOOR


def initial_world_success(config, pool):
    """The worlds' success averages a run starts with: 1/2 for every pooled world with learnability sampling on a
    family (every world at the highest weight until its episodes say otherwise), else None."""
    if config.family() is None or config.world_sampling != "learnability":
        return None
    return jnp.full(jax.tree.leaves(pool)[0].shape[:1], 0.5, jnp.float32)


def update_world_success(success: jax.Array, idx: jax.Array, done: jax.Array, won: jax.Array) -> jax.Array:
    """[P] the worlds' success averages after the episodes that ended (done [E]) in worlds idx [E]: each moves by
    LEARNABILITY_RATE towards its episode's outcome (won [E]); two endings in one world add both moves."""
    move = jnp.where(done, LEARNABILITY_RATE * (won.astype(jnp.float32) - success[idx]), 0.0)
    return success.at[idx].add(move)


def pooled_step(key: jax.Array, env_state, actions_unit: jax.Array, pool, idx: jax.Array, success=None):
    """One step of E environments in their pooled worlds idx [E], actions [E, N, 2] in [-1, 1]; an ended episode
    goes on in a world picked afresh: uniformly, or with `success` (the worlds' recent success [P], learnability
    sampling) by `learnability_weights`. (obs, states, reward, terminated, truncated, info, new idx [E], the stepped
    worlds' active searchers [E, N], the success averages after this step or None); info's global state and graph
    are those of the fresh episode where one began, as `env.core.step` gives them, and its final_* those of the
    step's end. The environments step without `env.core.step`'s own auto-reset (`step_env`, with the step key
    `step` would give it): an ended episode is reset once, in its new world."""
    from uavsearch import rng
    from uavsearch.env.core import critic_inputs, reset, step_env, with_final
    from uavsearch.env.dynamics import scale_actions

    e, n_pool = idx.shape[0], jax.tree.leaves(pool)[0].shape[0]
    k_env, k_pick, k_reset = rng.split(key, 3)
    envs = pick_worlds(pool, idx)
    actions = jax.vmap(scale_actions)(actions_unit, envs)
    k_steps = jax.vmap(lambda k: rng.split(k)[0])(rng.split(k_env, e))
    obs, env_state, reward, term, trunc, info = jax.vmap(step_env)(k_steps, env_state, actions, envs)
    info = with_final(obs, env_state, info)
    done = term | trunc
    if success is None:
        picked = jax.random.randint(k_pick, (e,), 0, n_pool)
    else:
        success = update_world_success(success, idx, done, info["success"])
        picked = jax.random.categorical(k_pick, jnp.log(learnability_weights(success)), shape=(e,))
    idx2 = jnp.where(done, picked, idx)
    fresh = pick_worlds(pool, idx2)
    obs0, state0 = jax.vmap(reset)(rng.split(k_reset, e), fresh)
    g0, graph0 = jax.vmap(critic_inputs)(state0, fresh)
    at_end = lambda a, b: jnp.where(done.reshape(done.shape + (1,) * (a.ndim - 1)), a, b)  # noqa: E731
    obs, env_state = at_end(obs0, obs), jax.tree.map(at_end, state0, env_state)
    info = {**info, "global_state": at_end(g0, info["global_state"]), "graph": jax.tree.map(at_end, graph0, info["graph"])}
    return obs, env_state, reward, term, trunc, info, idx2, envs.world.active, success


SPEED_CURRICULUM = (0.8, 1.2)  # the evader's speed factor at the first and the last step of a curriculum run


def curriculum_world(config, env, step: jax.Array):
    """The Env (or pool of worlds) a collection step flies at `step` environment steps: `env` itself, or with
    `evader_speed_curriculum` every world's evader speed times a factor rising linearly over the run's steps from
    0.8 to 1.2 (`SPEED_CURRICULUM`); a function of the step counter, so a resumed run goes on where it stopped."""
    if not config.evader_speed_curriculum:
        return env
    lo, hi = SPEED_CURRICULUM
    factor = lo + (hi - lo) * jnp.minimum(step / config.steps, 1.0)
    return type(env)(env.spec, env.world._replace(evader_speed=env.world.evader_speed * factor))


def own_world(env):
    """The Env a fresh state holds: its own buffers, so that a run loop donating the state never deletes
    the arrays of `world.bind`'s cached Env."""
    return jax.tree.map(jnp.copy, env)


def library_dots_only() -> dict:
    """XLA options that leave only dots to the CPU's library (YNNPACK) fusions; {} off the CPU.

    By default XLA:CPU also hands reductions to YNNPACK. That is what makes the environment fast,
    but on the SAC critics' tiny [batch, searchers, neighbours, heads] attention tensors those
    library reductions are slower than XLA's own loops (benchmarks/update_latency.py times the
    update both ways), while environments stepped together run several times slower without
    them (uavsearch/bench/xla_options.py), so only the SAC family,
    whose update dominates a training step, asks for this. Results differ from XLA's default
    only by floating-point rounding (tested).
    """
    if jax.default_backend() != "cpu":
        return {}
    return {"xla_cpu_experimental_ynn_fusion_type": "LIBRARY_FUSION_TYPE_DOT"}


def jit_run(trainer: Trainer, donate: bool = False):
    """`trainer.run` jitted with the trainer's compiler options (n, the step count, static)."""
    return jax.jit(trainer.run, static_argnums=1, donate_argnums=0 if donate else (),
                   compiler_options=trainer.compiler_options or None)  # fmt: skip


@functools.cache
def _many(run, options: tuple):
    """The jitted vmap of `run` over stacked states (cached, so that every call shares its compilations)."""

    def many(states, n: int):
        return jax.vmap(lambda s: run(s, n))(states)

    return jax.jit(many, static_argnums=1, donate_argnums=0, compiler_options=dict(options) or None)


def jit_many(trainer: Trainer):
    """`trainer.run` vmapped over states stacked on a leading axis (several runs, seeds or worlds of one spec
    in one program), jitted like `jit_run` with the state donated."""
    return _many(trainer.run, tuple(sorted((trainer.compiler_options or {}).items())))


def adam(lr: float, config, updates: int, max_grad_norm: float | None = None):
    """Adam with the optional linear decay to config.lr_final_fraction over `updates` steps,
    after clipping the gradient's global norm to `max_grad_norm` if one is given."""
    rate = optax.linear_schedule(lr, lr * config.lr_final_fraction, max(updates, 1)) if config.lr_decay else lr
    if max_grad_norm is None:
        return optax.adam(rate)
    return optax.chain(optax.clip_by_global_norm(max_grad_norm), optax.adam(rate))


def actor_live(config, step: jax.Array):
    """Whether the actors may be updated at `step` environment steps: after `config.actor_warmup`
    (True itself, not an array, without a warm-up, so that the program is then unchanged)."""
    return True if config.actor_warmup == 0 else step > config.actor_warmup


def gated(updates, live):
    """Optimiser updates where `live` (see `actor_live`), zeros elsewhere."""
    if live is True:
        return updates
    return jax.tree.map(lambda u: jnp.where(live, u, jnp.zeros_like(u)), updates)


def episode_metrics(reward, done, info) -> dict:
    """The per-step `train/` metrics the run loop summarises (returns etc. count where done)."""
    final = info["final_state"]
    return {"train/reward": reward, "train/done": done, "train/return": final.ret, "train/success": info["success"],
            "train/collision_departure": info["collision"] | info["departure"], "train/length": final.t}  # fmt: skip


def pure_train(trainer: Trainer, steps: int):
    """PureJaxRL's `train(key) -> (state, metrics)`: `steps` environment steps from a seed, no files.

    For the fastest CPU code, jit it with the trainer's options:
    `jax.jit(train, compiler_options=trainer.compiler_options)`.
    """

    def train(key: jax.Array):
        """Train from a seed key."""
        return trainer.run(trainer.init(key), steps)

    return train
