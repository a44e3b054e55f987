"""The off-policy loop shared by the SAC family and MADDPG: act, step, store, then update.

An algorithm supplies its learner (networks, targets, optimiser states; a pytree with an `actor`
field) through three pure functions, and this module does the rest: uniform random actions until
the replay holds one batch, `config.num_envs` environments stepped together (vmapped; one is stepped
as it is, with no environment axis), `config.updates_per_step` gradient updates after each collection
step once a batch is stored, running input normalisation, the Flashbax replay of true final
observations with `terminated` (not `truncated`) stored, and the per-step metrics. Steps count
environment transitions: a collection step takes num_envs of them. The world is the state's
(`world`), so the programs are the spec's alone. On a family (scenario family:train) the state holds the
pool of training worlds instead, and each environment flies one of them, picked afresh at each episode
(`trainer.pooled_step`); the environments then always have an environment axis, even one of them.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
from uavsearch import rng
from uavsearch.algorithms.common.normalizer import RunningNorm
from uavsearch.algorithms.common.replay import Transition, make_replay
from uavsearch.algorithms.common.team import ActorWeights, normalises_actor_inputs
from uavsearch.algorithms.common.trainer import (actor_live, curriculum_world, episode_metrics, initial_world_success,
                                                 own_world, pooled_reset, pooled_step)
from uavsearch.env.core import critic_inputs, reset, step
from uavsearch.env.dynamics import scale_actions
from uavsearch.env.observation import searchers_present


class OffPolicyState(NamedTuple):
    """Everything a run needs to continue exactly: learner, replay, env, key, step, and the world."""

    learner: Any
    replay: Any
    norm: RunningNorm
    env: Any  # the environments' states (leaves [E, ...] when num_envs > 1)
    obs: jax.Array  # [N, O], or [E, N, O] when num_envs > 1
    graph: Any  # GraphObs of the current step, or None when the learner does not read it
    key: jax.Array
    step: jax.Array  # int32 environment steps (transitions) taken
    world: Any  # the Env trained in (left out of checkpoints: the trainer's own); on a family, the pool [P]
    world_index: Any = None  # on a family, the pooled world of each environment [E]
    world_success: Any = None  # with learnability sampling, each pooled world's recent success [P]


def _environments(n_envs: int, family: bool):
    """(reset, step, graph_of) over `n_envs` environments: the environment's own for one (no environment
    axis: today's program of one environment), vmapped over split keys for more; on a family, the pooled
    ones: reset(key, pool) -> (obs, states, world indices), step(key, states, actions, pool, indices, success) ->
    (obs, states, reward, terminated, truncated, info, new indices, success), graph_of(states, pool, indices)."""
    graph_of = lambda state, env: critic_inputs(state, env)[1]  # noqa: E731
    if family:
        from uavsearch.algorithms.common.trainer import pick_worlds

        def reset_pooled(key, pool):
            obs, state, idx, _ = pooled_reset(key, pool, n_envs)
            return obs, state, idx

        def step_pooled(key, state, actions, pool, idx, success):
            out = pooled_step(key, state, actions, pool, idx, success)
            return *out[:7], out[8]

        def graph_pooled(state, pool, idx):
            return jax.vmap(graph_of)(state, pick_worlds(pool, idx))

        return reset_pooled, step_pooled, graph_pooled
    if n_envs == 1:
        return reset, step, graph_of

    def reset_all(key, env):
        return jax.vmap(reset, in_axes=(0, None))(rng.split(key, n_envs), env)

    def step_all(key, state, actions, env):
        return jax.vmap(step, in_axes=(0, 0, 0, None))(rng.split(key, n_envs), state, actions, env)

    return reset_all, step_all, jax.vmap(graph_of, in_axes=(0, None))


def make_offpolicy(config, spec, init_learner: Callable, explore: Callable, learn: Callable, uses_graph: bool):
    """(init, run, update) of an off-policy algorithm.

    uses_graph: whether the learner reads the graph inputs (GraphObs); if not, they are neither
    carried nor stored (None in the state and in every Transition), so replay holds only what is read.
    init_learner(key, obs [N, O], graph or None) -> learner;
    explore(key, learner, obs [..., N, O] as the actors read them) -> actions [..., N, 2] in [-1, 1];
    learn(learner, batch: Transition with normalised obs and the actors' own in actor_obs and actor_next_obs, key,
    live) -> (learner, metrics dict), where `live` (`trainer.actor_live`) is False during `config.actor_warmup`
    (the actors are then not to be updated). The actors read normalised observations too, unless they are
    entity actors (`team.normalises_actor_inputs`); the batch's `active` [B, N] marks the searchers of each
    transition's world on a family (None on one world: every searcher).
    """
    n_envs, n_updates = config.num_envs, config.updates_per_step
    family = config.family() is not None
    batched = n_envs > 1 or family
    replay = make_replay(config.buffer_size, config.batch_size, add_batches=batched)
    normalize = (lambda norm, x: norm(x)) if config.normalize_obs else (lambda norm, x: x)
    reads_norm = normalises_actor_inputs(config)
    reset_envs, step_envs, graph_of = _environments(n_envs, family)
    one = (lambda tree: jax.tree.map(lambda x: x[0], tree)) if batched else (lambda tree: tree)  # noqa: E731

    def init(key: jax.Array, env) -> OffPolicyState:
        """A fresh run in `env` (an Env of `spec`, or on a family the pool of its worlds): learner, an empty
        replay and the first episodes."""
        k_env, k_learner, k_run = jax.random.split(key, 3)
        if family:
            obs, env_state, idx = reset_envs(k_env, env)
            graph = graph_of(env_state, env, idx) if uses_graph else None
        else:
            (obs, env_state), idx = reset_envs(k_env, env), None
            graph = graph_of(env_state, env) if uses_graph else None
        o, g = one(obs), one(graph)
        example = Transition(o, jnp.zeros((spec.n_agents, 2)), jnp.zeros(()), jnp.zeros((), bool), o, g, g)
        return OffPolicyState(init_learner(k_learner, o, g), replay.init(example), RunningNorm.create(obs.shape[-1]),
                              env_state, obs, graph, k_run, jnp.zeros((), jnp.int32), own_world(env), idx,
                              initial_world_success(config, env))  # fmt: skip

    def update(ts: OffPolicyState, key: jax.Array) -> tuple[OffPolicyState, dict]:
        """One gradient step on a uniformly sampled batch."""
        k_sample, k_learn = rng.split(key)
        batch: Transition = replay.sample(ts.replay, k_sample).experience
        obs, next_obs = normalize(ts.norm, batch.obs), normalize(ts.norm, batch.next_obs)
        actor_obs, actor_next = (obs, next_obs) if reads_norm else (batch.obs, batch.next_obs)
        active = searchers_present(batch.obs) if family else None
        batch = batch._replace(obs=obs, next_obs=next_obs, actor_obs=actor_obs, actor_next_obs=actor_next, active=active)
        learner, metrics = learn(ts.learner, batch, k_learn, actor_live(config, ts.step))
        return ts._replace(learner=learner), {**metrics, "updated": jnp.ones((), bool)}

    def updates(ts: OffPolicyState, key: jax.Array) -> tuple[OffPolicyState, dict]:
        """`updates_per_step` gradient steps (metrics [U] for more than one)."""
        if n_updates == 1:
            return update(ts, key)
        return jax.lax.scan(update, ts, rng.split(key, n_updates))

    def skip(ts: OffPolicyState, key: jax.Array) -> tuple[OffPolicyState, dict]:
        """No update yet (fewer than one batch stored): zero metrics of the same shapes."""
        shapes = jax.eval_shape(updates, ts, key)[1]
        return ts, jax.tree.map(lambda s: jnp.zeros(s.shape, s.dtype), shapes)

    def env_step(ts: OffPolicyState, _) -> tuple[OffPolicyState, dict]:
        """Act, step the environments, store their transitions, then update if a batch is stored."""
        key, k_act, k_rand, k_env, k_upd = rng.split(ts.key, 5)
        warm = ~replay.can_sample(ts.replay)
        policy_act = explore(k_act, ts.learner, normalize(ts.norm, ts.obs) if reads_norm else ts.obs)
        random_act = rng.uniform(k_rand, policy_act.shape, -1.0, 1.0)
        action = jnp.where(warm, random_act, policy_act)
        world = curriculum_world(config, ts.world, ts.step)
        if family:
            obs, env_state, reward, term, trunc, info, idx, won = step_envs(k_env, ts.env, action, world,
                                                                            ts.world_index, ts.world_success)  # fmt: skip
            ts = ts._replace(world_success=won)
        else:
            obs, env_state, reward, term, trunc, info = step_envs(k_env, ts.env, scale_actions(action, world), world)
            idx = None
        graph, final_graph = (info["graph"], info["final_graph"]) if uses_graph else (None, None)
        tr = Transition(ts.obs, action, reward, term, info["final_obs"], ts.graph, final_graph)
        ts = ts._replace(replay=replay.add(ts.replay, tr), norm=ts.norm.update(ts.obs) if config.normalize_obs else ts.norm,
                         env=env_state, obs=obs, graph=graph, key=key, step=ts.step + n_envs, world_index=idx)  # fmt: skip
        ts, metrics = jax.lax.cond(replay.can_sample(ts.replay), updates, skip, ts, k_upd)
        return ts, {**metrics, **episode_metrics(reward, term | trunc, info)}

    def run(ts: OffPolicyState, n: int) -> tuple[OffPolicyState, dict]:
        """n environment steps (a multiple of num_envs) as n / num_envs collection steps in one scan; metrics
        are [n / num_envs, ...]: per environment and per update where there are several."""
        if n % n_envs:
            raise ValueError(f"run: n={n} environment steps must be a multiple of num_envs={n_envs}")
        return jax.lax.scan(env_step, ts, None, length=n // n_envs)

    return init, run, update


def actor_weights(ts) -> ActorWeights:
    """The acting part of a state whose learner has an `actor` field."""
    return ActorWeights(ts.learner.actor, ts.norm)


def set_actor_weights(ts, weights: ActorWeights, *targets: str):
    """The state with these actors (and, under the names in `targets`, their target copies) and statistics."""
    actors = {name: weights.actor for name in ("actor", *targets)}
    return ts._replace(learner=ts.learner._replace(**actors), norm=weights.norm)
