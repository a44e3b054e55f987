"""MADDPG on the shared off-policy loop: deterministic actors, one centralised critic, target networks.

With one team reward every searcher's centralised critic would learn the same function, so one
critic Q(o_1..o_N, a_1..a_N) serves all; searcher i's actor is trained through it with the other
searchers' replayed actions (the original MADDPG gradient). Shape legend: N searchers, B batch.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax

from uavsearch import rng
from uavsearch.algorithms.common.imitation import with_imitation
from uavsearch.algorithms.common.offpolicy import actor_weights, make_offpolicy, set_actor_weights
from uavsearch.algorithms.common.replay import Transition
from uavsearch.algorithms.common.team import TeamPolicy, apply_actors, init_actors, masked_actions, shares_actor
from uavsearch.algorithms.common.trainer import Trainer, adam, gated, over_spec, pure_train
from uavsearch.algorithms.maddpg import losses
from uavsearch.algorithms.maddpg.config import MADDPGConfig
from uavsearch.networks.actors import TanhActor
from uavsearch.networks.critics import MLPCritic, SetCritic
from uavsearch.networks.entity import entity_torso


class MADDPGLearner(NamedTuple):
    """Actors and critic, their targets, and the two optimiser states."""

    actor: Any
    critic: Any
    target_actor: Any
    target_critic: Any
    opt_actor: Any
    opt_critic: Any


def make_actor(config, params) -> TanhActor:
    """One searcher's deterministic actor for the observations of `params`: on an MLP torso, or with
    `actor="entity"` the entity torso (`networks/entity.py`)."""
    return TanhActor(hidden=config.hidden, torso=entity_torso(params, config.hidden) if config.actor == "entity" else None)


@over_spec
def make_trainer(config: MADDPGConfig, spec) -> Trainer:
    """Build the trainer of a config (env parameters from its scenario unless given)."""
    pooled = config.family() is not None  # on a family the critic reads the team as a set (`SetCritic`)
    critic_mod = SetCritic(hidden=config.hidden) if pooled else MLPCritic(hidden=config.hidden)
    actor_mod, shared = make_actor(config, spec), shares_actor(config)
    updates = config.gradient_updates
    opt_actor, opt_critic = adam(config.lr_actor, config, updates), adam(config.lr_critic, config, updates)

    def mu(params, obs):
        return apply_actors(actor_mod, params, obs, shared).action

    def q(params, obs, actions, active=None):
        b = obs.shape[0]
        # the searchers present: the set critic's third input, unread by the MLP critic
        return critic_mod.apply(params, obs.reshape(b, -1), masked_actions(actions, active).reshape(b, -1), active)

    def init_learner(key, obs, graph) -> MADDPGLearner:
        k_actor, k_critic = jax.random.split(key)
        actor = init_actors(actor_mod, k_actor, obs, shared)
        critic = critic_mod.init(k_critic, obs.reshape(1, -1), jnp.zeros((1, obs.shape[0] * 2)), None)
        return MADDPGLearner(actor, critic, actor, critic, opt_actor.init(actor), opt_critic.init(critic))

    def explore(key, ln: MADDPGLearner, obs):
        a = mu(ln.actor, obs)
        return jnp.clip(a + config.noise_std * rng.normal(key, a.shape), -1.0, 1.0)

    def learn(ln: MADDPGLearner, batch: Transition, key, live) -> tuple[MADDPGLearner, dict]:
        """One step of the critic, the actors and the targets."""
        del key
        active = batch.active  # on a family, the searchers of each transition's world (an absent one's action: zero)
        next_q = q(ln.target_critic, batch.next_obs, mu(ln.target_actor, batch.actor_next_obs), active)
        y = losses.td_target(batch.reward, batch.terminated, next_q, config.gamma)

        def critic_fn(params):
            pred = q(params, batch.obs, batch.action, active)
            return losses.critic_loss(pred, y), pred

        (q_loss, pred), g = jax.value_and_grad(critic_fn, has_aux=True)(ln.critic)
        upd, opt_critic_state = opt_critic.update(g, ln.opt_critic, ln.critic)
        critic = optax.apply_updates(ln.critic, upd)

        def actor_fn(params):
            mixes = losses.own_action_mixes(mu(params, batch.actor_obs), batch.action)  # [N, B, N, 2]
            return losses.actor_loss(jax.vmap(lambda a: q(critic, batch.obs, a, active))(mixes))

        pi_loss, g = jax.value_and_grad(actor_fn)(ln.actor)
        upd, opt_actor_state = opt_actor.update(g, ln.opt_actor, ln.actor)
        actor = optax.apply_updates(ln.actor, gated(upd, live))
        ln = MADDPGLearner(actor, critic, optax.incremental_update(actor, ln.target_actor, config.tau),
                           optax.incremental_update(critic, ln.target_critic, config.tau), opt_actor_state,
                           opt_critic_state)  # fmt: skip
        return ln, {"losses/q": q_loss, "losses/actor": pi_loss, "losses/q_mean": jnp.mean(pred)}

    init, run, update = make_offpolicy(config, spec, init_learner, explore, learn, uses_graph=False)
    policy = TeamPolicy(make_actor, config, None, spec.n_agents)
    trainer = Trainer(init, run, update, actor_weights, policy, config, None)
    return with_imitation(trainer, lambda ts, w: set_actor_weights(ts, w, "target_actor"))


def make_train(config: MADDPGConfig, env_params=None):
    """The pure `train(key) -> (state, metrics [steps])` of a config."""
    return pure_train(make_trainer(config, env_params), config.steps)
