"""One jitted CTDE soft actor-critic trainer for NGASAC, its ablations and MASAC (Algorithm 1).

`make_train(config)(key)` is pure (PureJaxRL contract: jit it, vmap it over seeds). The run loop
in `algorithms/common/runner.py` uses the same pieces chunk by chunk: `Trainer.init`, `Trainer.run`.
Shape legend: N searchers, O observation size, D = 2 action dimensions, B batch.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax

from uavsearch.algorithms.common.normalizer import RunningNorm
from uavsearch.algorithms.common.replay import Transition, make_replay
from uavsearch.algorithms.sac import losses
from uavsearch.algorithms.sac.config import SACConfig
from uavsearch.algorithms.sac.networks import make_networks
from uavsearch.algorithms.sac.policy import ActorWeights, SACPolicy
from uavsearch.env.core import critic_inputs, reset, step
from uavsearch.env.dynamics import scale_actions
from uavsearch.env.scenarios import make


class TrainState(NamedTuple):
    """Everything a run needs to continue exactly: networks, optimisers, replay, env, key, step."""

    actor: Any
    critic: Any
    target: Any
    log_alpha: jax.Array
    opt_actor: Any
    opt_critic: Any
    opt_alpha: Any
    replay: Any
    norm: RunningNorm
    env: Any
    obs: jax.Array  # [N, O]
    graph: Any
    key: jax.Array
    step: jax.Array  # int32 environment steps taken


class Trainer(NamedTuple):
    """What the run loop needs from an algorithm.

    init(key) -> state; run(state, n) -> (state, per-step metrics [n]) with n static;
    weights(state) -> what `policy` (a hashable weights -> Policy builder) acts with;
    update(state, key) -> (state, losses): one gradient step alone (for benchmarks).
    """

    init: Any
    run: Any
    update: Any
    weights: Any
    policy: Any
    config: SACConfig
    env_params: Any


def _optimizer(lr: float, config: SACConfig, updates: int):
    """Adam with the optional linear decay to lr_final_fraction over `updates` steps."""
    if not config.lr_decay:
        return optax.adam(lr)
    return optax.adam(optax.linear_schedule(lr, lr * config.lr_final_fraction, max(updates, 1)))


def make_trainer(config: SACConfig, env_params=None) -> Trainer:
    """Build the trainer of a config (env parameters from its scenario unless given)."""
    config = config.validate()
    env_params = env_params or make(config.scenario, config.evader, **config.env_overrides())
    nets = make_networks(config)
    replay = make_replay(config.buffer_size, config.batch_size)
    updates = config.steps - config.batch_size + 1
    opt_actor = _optimizer(config.lr_actor, config, updates)
    opt_critic = _optimizer(config.lr_critic, config, updates)
    opt_alpha = _optimizer(config.lr_alpha, config, updates)
    n_agents = env_params.n_agents
    target_entropy = -float(n_agents * 2)  # -N dim(a), joint entropy
    normalize = (lambda norm, x: norm(x)) if config.normalize_obs else (lambda norm, x: x)

    def init(key: jax.Array) -> TrainState:
        """A fresh run: networks, optimisers, an empty replay and the first episode."""
        k_env, k_nets, k_run = jax.random.split(key, 3)
        obs, env_state = reset(k_env, env_params)
        _, graph = critic_inputs(env_state, env_params)
        actor, critic = nets.init(k_nets, obs, graph)
        log_alpha = jnp.log(jnp.asarray(config.init_alpha, jnp.float32))
        example = Transition(obs, jnp.zeros((n_agents, 2)), jnp.zeros(()), jnp.zeros((), bool), obs, graph, graph)
        return TrainState(actor, critic, critic, log_alpha, opt_actor.init(actor), opt_critic.init(critic),
                          opt_alpha.init(log_alpha), replay.init(example), RunningNorm.create(obs.shape[-1]),
                          env_state, obs, graph, k_run, jnp.zeros((), jnp.int32))  # fmt: skip

    def update(ts: TrainState, key: jax.Array) -> tuple[TrainState, dict]:
        """One gradient step of the critics, the actors, the temperature and the targets."""
        k_sample, k_next, k_drop, k_new = jax.random.split(key, 4)
        batch: Transition = replay.sample(ts.replay, k_sample).experience
        obs, next_obs = normalize(ts.norm, batch.obs), normalize(ts.norm, batch.next_obs)
        alpha = jnp.exp(ts.log_alpha)
        next_act, next_logp = nets.sample(k_next, ts.actor, next_obs)
        next_q = nets.q(ts.target, next_obs, next_act, batch.next_graph)
        y = losses.td_target(batch.reward, batch.terminated, next_q, next_logp, alpha, config.gamma)

        def critic_fn(params):
            q = nets.q(params, obs, batch.action, batch.graph, k_drop)
            return losses.critic_loss(q, y), q

        (q_loss, q), g = jax.value_and_grad(critic_fn, has_aux=True)(ts.critic)
        upd, opt_critic_state = opt_critic.update(g, ts.opt_critic, ts.critic)
        critic = optax.apply_updates(ts.critic, upd)

        def actor_fn(params):
            act, logp = nets.sample(k_new, params, obs)
            return losses.actor_loss(nets.q(critic, obs, act, batch.graph), logp, alpha), logp

        (pi_loss, logp), g = jax.value_and_grad(actor_fn, has_aux=True)(ts.actor)
        upd, opt_actor_state = opt_actor.update(g, ts.opt_actor, ts.actor)
        actor = optax.apply_updates(ts.actor, upd)

        a_loss, g = jax.value_and_grad(losses.alpha_loss)(ts.log_alpha, logp, target_entropy)
        upd, opt_alpha_state = opt_alpha.update(g, ts.opt_alpha, ts.log_alpha)
        log_alpha = optax.apply_updates(ts.log_alpha, upd)

        target = optax.incremental_update(critic, ts.target, config.tau)  # eq. 44
        ts = ts._replace(actor=actor, critic=critic, target=target, log_alpha=log_alpha, opt_actor=opt_actor_state,
                         opt_critic=opt_critic_state, opt_alpha=opt_alpha_state)  # fmt: skip
        metrics = {"losses/q": q_loss, "losses/actor": pi_loss, "losses/alpha": a_loss, "losses/q_mean": jnp.mean(q),
                   "losses/alpha_value": alpha, "losses/entropy": -jnp.mean(logp)}  # fmt: skip
        return ts, metrics

    def skip(ts: TrainState, key: jax.Array) -> tuple[TrainState, dict]:
        """No update yet (fewer than one batch stored): the same metrics, as NaN-free zeros."""
        zero = jnp.zeros(())
        names = ("losses/q", "losses/actor", "losses/alpha", "losses/q_mean", "losses/entropy")
        return ts, {**{k: zero for k in names}, "losses/alpha_value": jnp.exp(ts.log_alpha)}

    def env_step(ts: TrainState, _) -> tuple[TrainState, dict]:
        """Act, step the environment, store the transition, then update once if a batch is stored."""
        key, k_act, k_rand, k_env, k_upd = jax.random.split(ts.key, 5)
        warm = ~replay.can_sample(ts.replay)
        policy_act, _ = nets.sample(k_act, ts.actor, normalize(ts.norm, ts.obs))
        random_act = jax.random.uniform(k_rand, policy_act.shape, minval=-1.0, maxval=1.0)
        action = jnp.where(warm, random_act, policy_act)
        obs, env_state, reward, term, trunc, info = step(k_env, ts.env, scale_actions(action, env_params), env_params)
        tr = Transition(ts.obs, action, reward, term, info["final_obs"], ts.graph, info["final_graph"])
        ts = ts._replace(replay=replay.add(ts.replay, tr), norm=ts.norm.update(ts.obs) if config.normalize_obs else ts.norm,
                         env=env_state, obs=obs, graph=info["graph"], key=key, step=ts.step + 1)  # fmt: skip
        ts, metrics = jax.lax.cond(replay.can_sample(ts.replay), update, skip, ts, k_upd)
        done = term | trunc
        final = info["final_state"]
        metrics.update({"train/reward": reward, "train/done": done, "train/return": final.ret,
                        "train/success": info["success"], "train/collision_departure": info["collision"] | info["departure"],
                        "train/length": final.t})  # fmt: skip
        return ts, metrics

    def run(ts: TrainState, n: int) -> tuple[TrainState, dict]:
        """n environment steps (each with its update) in one scan; metrics are [n]."""
        return jax.lax.scan(env_step, ts, None, length=n)

    def weights(ts: TrainState) -> ActorWeights:
        """The acting part of a state."""
        return ActorWeights(ts.actor, ts.norm)

    return Trainer(init, run, update, weights, SACPolicy(config, env_params, n_agents), config, env_params)


def make_train(config: SACConfig, env_params=None):
    """The pure `train(key) -> (TrainState, metrics [steps])` of a config (no evaluation, no files)."""
    trainer = make_trainer(config, env_params)

    def train(key: jax.Array):
        """Train for config.steps from a seed key."""
        return trainer.run(trainer.init(key), config.steps)

    return train
