"""One jitted CTDE soft actor-critic trainer for NGASAC, its ablations and MASAC (Algorithm 1).

`make_train(config)(key)` is pure (PureJaxRL contract: jit it, vmap it over seeds). The run loop
in `algorithms/common/runner.py` uses the same pieces chunk by chunk: `Trainer.init`, `Trainer.run`.
Collection, replay and normalisation are the shared off-policy loop (`common/offpolicy.py`); this
module is the SAC learner: twin-Q (eq. 43), actor (eq. 45), temperature (eq. 46), targets (eq. 44).
Shape legend: N searchers, O observation size, D = 2 action dimensions, B batch.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax

from uavsearch import rng
from uavsearch.algorithms.common.imitation import with_imitation
from uavsearch.algorithms.common.offpolicy import actor_weights, make_offpolicy, set_actor_weights
from uavsearch.algorithms.common.trainer import Trainer, adam, gated, library_dots_only, over_spec, pure_train
from uavsearch.algorithms.common.replay import Transition
from uavsearch.algorithms.common.team import TeamPolicy
from uavsearch.algorithms.sac import losses
from uavsearch.algorithms.sac.config import SACConfig
from uavsearch.algorithms.sac.networks import make_actor, make_networks


class SACLearner(NamedTuple):
    """Actors, twin critic and its target, the log-temperature, their optimiser states, and with
    `config.anchor_weight` the actors the run started from (else None: no leaves, the same checkpoints)."""

    actor: Any
    critic: Any
    target: Any
    log_alpha: jax.Array
    opt_actor: Any
    opt_critic: Any
    opt_alpha: Any
    anchor: Any = None


@over_spec
def make_trainer(config: SACConfig, spec) -> Trainer:
    """Build the trainer of a config (env parameters from its scenario unless given)."""
    nets = make_networks(config, spec)
    updates = config.gradient_updates
    opt_actor = adam(config.lr_actor, config, updates)
    opt_critic = adam(config.lr_critic, config, updates)
    opt_alpha = adam(config.lr_alpha, config, updates)
    anchored = config.anchor_weight > 0

    def init_learner(key, obs, graph) -> SACLearner:
        actor, critic = nets.init(key, obs, graph)
        log_alpha = jnp.log(jnp.asarray(config.init_alpha, jnp.float32))
        return SACLearner(actor, critic, critic, log_alpha, opt_actor.init(actor), opt_critic.init(critic),
                          opt_alpha.init(log_alpha), actor if anchored else None)  # fmt: skip

    def explore(key, learner: SACLearner, obs):
        return nets.sample(key, learner.actor, obs)[0]

    def learn(ln: SACLearner, batch: Transition, key, live) -> tuple[SACLearner, dict]:
        """One gradient step of the critics, the actors, the temperature and the targets."""
        k_next, k_drop, k_new = rng.split(key, 3)
        alpha, active = jnp.exp(ln.log_alpha), batch.active
        next_act, next_logp = nets.sample(k_next, ln.actor, batch.actor_next_obs, active)
        next_q = nets.q(ln.target, batch.next_obs, next_act, batch.next_graph, active=active)
        y = losses.td_target(batch.reward, batch.terminated, next_q, next_logp, alpha, config.gamma)

        def critic_fn(params):
            q = nets.q(params, batch.obs, batch.action, batch.graph, k_drop, active)
            return losses.critic_loss(q, y), q

        (q_loss, q), g = jax.value_and_grad(critic_fn, has_aux=True)(ln.critic)
        upd, opt_critic_state = opt_critic.update(g, ln.opt_critic, ln.critic)
        critic = optax.apply_updates(ln.critic, upd)

        def actor_fn(params):
            act, logp = nets.sample(k_new, params, batch.actor_obs, active)
            q_new = nets.q(critic, batch.obs, act, batch.graph, active=active)
            loss = losses.actor_loss(q_new, logp, alpha)
            if not anchored:
                return loss, (logp,)
            start = nets.mode(ln.anchor, batch.actor_obs)
            pull = losses.anchor_pull(q_new, nets.mode(params, batch.actor_obs), start, active)
            return loss + config.anchor_weight * pull, (logp, pull)

        (pi_loss, aux), g = jax.value_and_grad(actor_fn, has_aux=True)(ln.actor)
        logp = aux[0]
        upd, opt_actor_state = opt_actor.update(g, ln.opt_actor, ln.actor)
        actor = optax.apply_updates(ln.actor, gated(upd, live))

        goal = losses.target_entropy(spec.n_agents, active)
        a_loss, g = jax.value_and_grad(losses.alpha_loss)(ln.log_alpha, logp, goal)
        upd, opt_alpha_state = opt_alpha.update(g, ln.opt_alpha, ln.log_alpha)
        # the temperature is held with the actors: it could only grow without bound while they cannot answer
        log_alpha = optax.apply_updates(ln.log_alpha, gated(upd, live))

        target = optax.incremental_update(critic, ln.target, config.tau)  # eq. 44
        ln = SACLearner(actor, critic, target, log_alpha, opt_actor_state, opt_critic_state, opt_alpha_state,
                        ln.anchor)  # fmt: skip
        metrics = {"losses/q": q_loss, "losses/actor": pi_loss, "losses/alpha": a_loss, "losses/q_mean": jnp.mean(q),
                   "losses/alpha_value": alpha, "losses/entropy": -jnp.mean(logp)}  # fmt: skip
        if anchored:
            metrics["losses/anchor"] = aux[1]
        return ln, metrics

    init, run, update = make_offpolicy(config, spec, init_learner, explore, learn, uses_graph=config.use_graph)
    policy = TeamPolicy(make_actor, config, None, spec.n_agents)
    trainer = Trainer(init, run, update, actor_weights, policy, config, None, library_dots_only())
    # set actors (the imitated ones, or a checkpoint's on a restart) become the anchor too: the run's start
    return with_imitation(trainer, lambda ts, w: set_actor_weights(ts, w, *(("anchor",) if anchored else ())))


def make_train(config: SACConfig, env_params=None):
    """The pure `train(key) -> (state, metrics [steps])` of a config (no evaluation, no files)."""
    return pure_train(make_trainer(config, env_params), config.steps)
