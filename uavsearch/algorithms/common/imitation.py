"""Actors that start as the heuristic planner: DAgger (Ross, Gordon & Bagnell 2011), beyond the paper.

Round 0 rolls out the heuristic; each later round rolls out the actors trained so far. Every visited
observation is labelled with the heuristic's action there (its carry follows the rolled-out
episode), and after each round the actors regress on the labels of all rounds so far: the squared
error of their deterministic action in the actors' units (`dynamics.unscale_actions`), plus, for
actors with a spread, a pull of the log-std towards log(imitation_std), so that training starts
from a policy that explores around the heuristic rather than with unit spread. The input
statistics take every round's observations, as training would. All of it is one pure function of
the key and the world (traced: one program per spec), so `Trainer.init` stays pure. Shape legend:
R rounds, T steps per round, E environments, M = T E samples per round, N searchers, O observation size.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import optax

from uavsearch.algorithms.common.team import ActorWeights, apply_actors, normalises_actor_inputs, shares_actor
from uavsearch.algorithms.common.trainer import Trainer
from uavsearch.algorithms.heuristic.policy import make_heuristic
from uavsearch.env.core import reset, step
from uavsearch.env.dynamics import unscale_actions

ENVS, BATCH, LR = 16, 256, 1e-3  # environments per round, samples per update, Adam's rate (choices)
STREAM = 0x1A17  # the key fold of imitation, apart from the trainer's own draws


def with_imitation(trainer: Trainer, set_weights) -> Trainer:
    """The trainer itself, or (config.imitation == "dagger") one whose `init` imitates the heuristic.

    set_weights(state, ActorWeights) -> state puts the imitated actors and statistics in a state; the
    trainer keeps it as `Trainer.set_weights` either way.
    """
    trainer = trainer._replace(set_weights=set_weights)
    if trainer.config.imitation == "none":
        return trainer
    pretrain = make_pretrain(trainer)

    def init(key: jax.Array, env):
        state = trainer.init(key, env)
        return set_weights(state, pretrain(trainer.weights(state), jax.random.fold_in(key, STREAM), state.world)[0])

    return trainer._replace(init=init)


def imitation_loss(module, shared: bool, actor, obs: jax.Array, target: jax.Array, log_std: float) -> jax.Array:
    """Mean squared error of the actors' mode against target unit actions [B, N, 2], plus the log-std pull."""
    dist = apply_actors(module, actor, obs, shared)
    loss = jnp.mean((dist.mode() - target) ** 2)
    if hasattr(dist, "log_std"):
        loss = loss + jnp.mean((dist.clamped_log_std() - log_std) ** 2)
    return loss


def make_pretrain(trainer: Trainer):
    """pretrain(weights, key, env) -> (weights, final loss per round [R]): DAgger of the heuristic in the Env `env`
    (`trainer.env` for a bound trainer's own world)."""
    cfg = trainer.config
    shared = shares_actor(cfg)
    team = trainer.policy.world_builder()
    rounds, t_len = cfg.imitation_rounds, max(cfg.imitation_steps // ENVS, 1)
    opt, log_std = optax.adam(LR), float(jnp.log(cfg.imitation_std))
    normalize = (lambda n, x: n(x)) if normalises_actor_inputs(cfg) else (lambda n, x: x)
    env_reset = jax.vmap(reset, in_axes=(0, None))
    env_step = jax.vmap(step, in_axes=(0, 0, 0, None))

    def collect(weights: ActorWeights, carry, key, use_heuristic, params, heuristic):
        """T steps of E environments acted by the heuristic or the actors: (carry, (obs, labels) [T, E, ...])."""
        label, fresh = jax.vmap(heuristic.act), jax.vmap(heuristic.init)
        acting = team(weights, params)

        def one(c, k):
            env, obs, memory = c
            k_label, k_env, k_fresh = jax.random.split(k, 3)
            wanted, memory = label(jax.random.split(k_label, ENVS), obs, memory)
            own = jax.vmap(lambda o: acting.act(None, o, ())[0])(obs)  # the team policy's own acting
            obs_next, env, _, term, trunc, _ = env_step(jax.random.split(k_env, ENVS), env,
                                                        jnp.where(use_heuristic, wanted, own), params)  # fmt: skip
            done = term | trunc
            new = fresh(jax.random.split(k_fresh, ENVS))
            memory = jax.tree.map(lambda a, b: jnp.where(done.reshape(done.shape + (1,) * (a.ndim - 1)), a, b), new, memory)
            return (env, obs_next, memory), (obs, unscale_actions(wanted, params))

        return jax.lax.scan(one, carry, jax.random.split(key, t_len))

    def fit(module, actor, opt_state, norm, data, filled, key):
        """imitation_updates minibatch steps on samples drawn uniformly from the filled rounds."""
        obs_all, target_all = data  # [R, M, N, O], [R, M, N, 2]

        def update(c, k):
            actor, opt_state = c
            k_round, k_item = jax.random.split(k)
            r = jax.random.randint(k_round, (BATCH,), 0, filled)
            i = jax.random.randint(k_item, (BATCH,), 0, obs_all.shape[1])
            loss, grads = jax.value_and_grad(lambda a: imitation_loss(module, shared, a, normalize(norm, obs_all[r, i]),
                                                                      target_all[r, i], log_std))(actor)  # fmt: skip
            upd, opt_state = opt.update(grads, opt_state, actor)
            return (optax.apply_updates(actor, upd), opt_state), loss

        (actor, opt_state), losses = jax.lax.scan(update, (actor, opt_state), jax.random.split(key, cfg.imitation_updates))
        return actor, opt_state, losses[-1]

    def pretrain(weights: ActorWeights, key: jax.Array, params):
        k_env, k_memory, k_rounds = jax.random.split(key, 3)
        heuristic = make_heuristic(params)
        module = trainer.policy.make_actor(cfg, params)
        obs, env = env_reset(jax.random.split(k_env, ENVS), params)
        carry = (env, obs, jax.vmap(heuristic.init)(jax.random.split(k_memory, ENVS)))
        m, n, o = t_len * ENVS, obs.shape[1], obs.shape[2]
        data = (jnp.zeros((rounds, m, n, o)), jnp.zeros((rounds, m, n, 2)))

        def one_round(c, xs):
            weights, opt_state, carry, data = c
            r, key = xs
            k_collect, k_fit = jax.random.split(key)
            carry, (obs_r, target_r) = collect(weights, carry, k_collect, r == 0, params, heuristic)
            data = tuple(d.at[r].set(x.reshape((m,) + x.shape[2:])) for d, x in zip(data, (obs_r, target_r)))
            norm = weights.norm.update(obs_r) if cfg.normalize_obs else weights.norm
            actor, opt_state, loss = fit(module, weights.actor, opt_state, norm, data, r + 1, k_fit)
            return (ActorWeights(actor, norm), opt_state, carry, data), loss

        c0 = (weights, opt.init(weights.actor), carry, data)
        (weights, _, _, _), losses = jax.lax.scan(one_round, c0, (jnp.arange(rounds), jax.random.split(k_rounds, rounds)))
        return weights, losses

    return jax.jit(pretrain)
