"""The off-policy loop shared by the SAC family and MADDPG: act, step, store, update once per step.

An algorithm supplies its learner (networks, targets, optimiser states; a pytree with an `actor`
field) through three pure functions, and this module does the rest: uniform random actions until
the replay holds one batch, one environment, running input normalisation, the Flashbax replay of
true final observations with `terminated` (not `truncated`) stored, and the per-step metrics. The world
is the state's (`world`), so the programs are the spec's alone.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
from uavsearch import rng
from uavsearch.algorithms.common.normalizer import RunningNorm
from uavsearch.algorithms.common.replay import Transition, make_replay
from uavsearch.algorithms.common.team import ActorWeights
from uavsearch.algorithms.common.trainer import actor_live, episode_metrics, own_world
from uavsearch.env.core import critic_inputs, reset, step
from uavsearch.env.dynamics import scale_actions


class OffPolicyState(NamedTuple):
    """Everything a run needs to continue exactly: learner, replay, env, key, step, and the world."""

    learner: Any
    replay: Any
    norm: RunningNorm
    env: Any
    obs: jax.Array  # [N, O]
    graph: Any  # GraphObs of the current step, or None when the learner does not read it
    key: jax.Array
    step: jax.Array  # int32 environment steps taken
    world: Any  # the Env trained in (left out of checkpoints: the trainer's own)


def make_offpolicy(config, spec, init_learner: Callable, explore: Callable, learn: Callable, uses_graph: bool):
    """(init, run, update) of an off-policy algorithm.

    uses_graph: whether the learner reads the graph inputs (GraphObs); if not, they are neither
    carried nor stored (None in the state and in every Transition), so replay holds only what is read.
    init_learner(key, obs [N, O], graph or None) -> learner;
    explore(key, learner, obs [N, O] normalised) -> actions [N, 2] in [-1, 1];
    learn(learner, batch: Transition with normalised obs, key, live) -> (learner, metrics dict), where
    `live` (`trainer.actor_live`) is False during `config.actor_warmup` (the actors are then not to be updated).
    """
    replay = make_replay(config.buffer_size, config.batch_size)
    normalize = (lambda norm, x: norm(x)) if config.normalize_obs else (lambda norm, x: x)

    def init(key: jax.Array, env) -> OffPolicyState:
        """A fresh run in `env` (an Env of `spec`): learner, an empty replay and the first episode."""
        k_env, k_learner, k_run = jax.random.split(key, 3)
        obs, env_state = reset(k_env, env)
        graph = critic_inputs(env_state, env)[1] if uses_graph else None
        example = Transition(obs, jnp.zeros((spec.n_agents, 2)), jnp.zeros(()), jnp.zeros((), bool), obs, graph, graph)
        return OffPolicyState(init_learner(k_learner, obs, graph), replay.init(example), RunningNorm.create(obs.shape[-1]),
                              env_state, obs, graph, k_run, jnp.zeros((), jnp.int32), own_world(env))  # fmt: skip

    def update(ts: OffPolicyState, key: jax.Array) -> tuple[OffPolicyState, dict]:
        """One gradient step on a uniformly sampled batch."""
        k_sample, k_learn = rng.split(key)
        batch: Transition = replay.sample(ts.replay, k_sample).experience
        batch = batch._replace(obs=normalize(ts.norm, batch.obs), next_obs=normalize(ts.norm, batch.next_obs))
        learner, metrics = learn(ts.learner, batch, k_learn, actor_live(config, ts.step))
        return ts._replace(learner=learner), {**metrics, "updated": jnp.ones((), bool)}

    def skip(ts: OffPolicyState, key: jax.Array) -> tuple[OffPolicyState, dict]:
        """No update yet (fewer than one batch stored): zero metrics of the same shapes."""
        shapes = jax.eval_shape(update, ts, key)[1]
        return ts, jax.tree.map(lambda s: jnp.zeros(s.shape, s.dtype), shapes)

    def env_step(ts: OffPolicyState, _) -> tuple[OffPolicyState, dict]:
        """Act, step the environment, store the transition, then update once if a batch is stored."""
        key, k_act, k_rand, k_env, k_upd = rng.split(ts.key, 5)
        warm = ~replay.can_sample(ts.replay)
        policy_act = explore(k_act, ts.learner, normalize(ts.norm, ts.obs))
        random_act = rng.uniform(k_rand, policy_act.shape, -1.0, 1.0)
        action = jnp.where(warm, random_act, policy_act)
        obs, env_state, reward, term, trunc, info = step(k_env, ts.env, scale_actions(action, ts.world), ts.world)
        graph, final_graph = (info["graph"], info["final_graph"]) if uses_graph else (None, None)
        tr = Transition(ts.obs, action, reward, term, info["final_obs"], ts.graph, final_graph)
        ts = ts._replace(replay=replay.add(ts.replay, tr), norm=ts.norm.update(ts.obs) if config.normalize_obs else ts.norm,
                         env=env_state, obs=obs, graph=graph, key=key, step=ts.step + 1)  # fmt: skip
        ts, metrics = jax.lax.cond(replay.can_sample(ts.replay), update, skip, ts, k_upd)
        return ts, {**metrics, **episode_metrics(reward, term | trunc, info)}

    def run(ts: OffPolicyState, n: int) -> tuple[OffPolicyState, dict]:
        """n environment steps (each with its update) in one scan; metrics are [n]."""
        return jax.lax.scan(env_step, ts, None, length=n)

    return init, run, update


def actor_weights(ts) -> ActorWeights:
    """The acting part of a state whose learner has an `actor` field."""
    return ActorWeights(ts.learner.actor, ts.norm)


def set_actor_weights(ts, weights: ActorWeights, *targets: str):
    """The state with these actors (and, under the names in `targets`, their target copies) and statistics."""
    actors = {name: weights.actor for name in ("actor", *targets)}
    return ts._replace(learner=ts.learner._replace(**actors), norm=weights.norm)
