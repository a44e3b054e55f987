"""Actors that start as the heuristic planner: DAgger (Ross, Gordon & Bagnell 2011), beyond the paper.

Round 0 rolls out the heuristic; each later round rolls out the actors trained so far. Every visited
observation is labelled with the heuristic's action there (its carry follows the rolled-out
episode), and after each round the actors regress on the labels of all rounds so far: the squared
error of their deterministic action in the actors' units (`dynamics.unscale_actions`), plus, for
actors with a spread, a pull of the log-std towards log(imitation_std), so that training starts
from a policy that explores around the heuristic rather than with unit spread. The input
statistics take every round's observations, as training would. All of it is one pure function of
the key and the world (traced: one program per spec), so `Trainer.init` stays pure. On a family
(scenario family:train) the world is the training pool: each environment flies a pooled world, another at
each episode's end (`trainer.pooled_step`), its heuristic is that world's, and the regression counts the
searchers each world has. Shape legend:
R rounds, T steps per round, E environments, M = T E samples per round, N searchers, O observation size.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import optax

from uavsearch.algorithms.common.team import (ActorWeights, apply_actors, masked_mean, normalises_actor_inputs,
                                              shares_actor)
from uavsearch.algorithms.common.trainer import Trainer, pick_worlds, pooled_reset, pooled_step
from uavsearch.algorithms.heuristic.policy import make_heuristic
from uavsearch.env.core import reset, step
from uavsearch.env.dynamics import unscale_actions
from uavsearch.env.observation import searchers_present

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


def _mean(x: jax.Array, active) -> jax.Array:
    """Mean of x [B, N, D] over every entry, or over the active searchers' (`active` [B, N])."""
    return masked_mean(x, None if active is None else jnp.broadcast_to(active[..., None], x.shape))


def imitation_loss(module, shared: bool, actor, obs: jax.Array, target: jax.Array, log_std: float,
                   active=None) -> jax.Array:  # fmt: skip
    """Mean squared error of the actors' mode against target unit actions [B, N, 2], plus the log-std pull; with
    `active` [B, N], over the searchers there only."""
    dist = apply_actors(module, actor, obs, shared)
    loss = _mean((dist.mode() - target) ** 2, active)
    if hasattr(dist, "log_std"):
        loss = loss + _mean((dist.clamped_log_std() - log_std) ** 2, active)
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
    family = cfg.family() is not None
    env_reset = jax.vmap(reset, in_axes=(0, None))
    env_step = jax.vmap(step, in_axes=(0, 0, 0, None))

    def collect(weights: ActorWeights, carry, key, use_heuristic, params, heuristic):
        """T steps of E environments acted by the heuristic or the actors: (carry, (obs, labels) [T, E, ...])."""
        fresh = jax.vmap(heuristic.init)
        if family:  # params: the pool; each environment's world is carry's last entry
            def label(keys, obs, memory, idx):
                return jax.vmap(lambda k, o, m, w: make_heuristic(w).act(k, o, m))(keys, obs, memory,
                                                                                  pick_worlds(params, idx))  # fmt: skip

            def own_act(obs, idx):
                return jax.vmap(lambda o, w: team(weights, w).act(None, o, ())[0])(obs, pick_worlds(params, idx))

            def env_go(k, env, actions, idx):
                unit = jax.vmap(unscale_actions)(actions, pick_worlds(params, idx))
                obs, env, _, term, trunc, _, idx, _, _ = pooled_step(k, env, unit, params, idx)
                return obs, env, term | trunc, idx

            def unit_labels(wanted, idx):
                return jax.vmap(unscale_actions)(wanted, pick_worlds(params, idx))
        else:
            acting = team(weights, params)

            def label(keys, obs, memory, idx):
                return jax.vmap(heuristic.act)(keys, obs, memory)

            def own_act(obs, idx):
                return jax.vmap(lambda o: acting.act(None, o, ())[0])(obs)  # the team policy's own acting

            def env_go(k, env, actions, idx):
                obs, env, _, term, trunc, _ = env_step(jax.random.split(k, ENVS), env, actions, params)
                return obs, env, term | trunc, idx

            def unit_labels(wanted, idx):
                return unscale_actions(wanted, params)

        def one(c, k):
            env, obs, memory, idx = c
            k_label, k_env, k_fresh = jax.random.split(k, 3)
            wanted, memory = label(jax.random.split(k_label, ENVS), obs, memory, idx)
            labels = unit_labels(wanted, idx)  # those of the world each observation was made in
            obs_next, env, done, idx = env_go(k_env, env, jnp.where(use_heuristic, wanted, own_act(obs, idx)), idx)
            new = fresh(jax.random.split(k_fresh, ENVS))
            memory = jax.tree.map(lambda a, b: jnp.where(done.reshape(done.shape + (1,) * (a.ndim - 1)), a, b), new, memory)
            return (env, obs_next, memory, idx), (obs, labels)

        return jax.lax.scan(one, carry, jax.random.split(key, t_len))

    def fit(module, actor, opt_state, norm, data, filled, key):
        """imitation_updates minibatch steps on samples drawn uniformly from the filled rounds."""
        obs_all, target_all = data  # [R, M, N, O], [R, M, N, 2]

        def update(c, k):
            actor, opt_state = c
            k_round, k_item = jax.random.split(k)
            r = jax.random.randint(k_round, (BATCH,), 0, filled)
            i = jax.random.randint(k_item, (BATCH,), 0, obs_all.shape[1])
            obs = obs_all[r, i]
            active = searchers_present(obs) if family else None
            loss, grads = jax.value_and_grad(lambda a: imitation_loss(module, shared, a, normalize(norm, obs),
                                                                      target_all[r, i], log_std, active))(actor)  # fmt: skip
            upd, opt_state = opt.update(grads, opt_state, actor)
            return (optax.apply_updates(actor, upd), opt_state), loss

        (actor, opt_state), losses = jax.lax.scan(update, (actor, opt_state), jax.random.split(key, cfg.imitation_updates))
        return actor, opt_state, losses[-1]

    def pretrain(weights: ActorWeights, key: jax.Array, params):
        k_env, k_memory, k_rounds = jax.random.split(key, 3)
        if family:  # params: the pool of worlds [P]; the heuristic's carry is the same in every world of the spec
            obs, env, idx, _ = pooled_reset(k_env, params, ENVS)
            one_world = pick_worlds(params, 0)
        else:
            (obs, env), idx, one_world = env_reset(jax.random.split(k_env, ENVS), params), None, params
        heuristic = make_heuristic(one_world)
        module = trainer.policy.make_actor(cfg, one_world)
        carry = (env, obs, jax.vmap(heuristic.init)(jax.random.split(k_memory, ENVS)), idx)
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
