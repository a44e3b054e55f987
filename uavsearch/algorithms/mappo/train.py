"""MAPPO: vectorised collection in one scan, GAE, minibatch epochs of the clipped surrogate and value loss.

The actor is NGASAC's Gaussian actor without flows (`networks/actors.py`, tanh-squashed): a stored
pre-squash sample u keeps its exact log-density, and the squash's Jacobian cancels in the PPO ratio.
The value V(s) reads the normalised global state (eq. 14). The world is the state's (`world`), so the
programs are the spec's alone. On a family (scenario family:train) the state holds a pool of P worlds
drawn from its training split at the start, and each environment flies one of them, another drawn
uniformly at each episode's end; the surrogate and entropy then count the searchers of each world only.
With memory gru the actor carries a GRU state per searcher (`networks/recurrent.py`), and learning replays
chunks of seq_len steps from the stored carry of their first step.
Shape legend: E envs, T rollout steps, L seq_len, P pooled worlds, N searchers, O observation size, S global-state size.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax

from uavsearch import rng
from uavsearch.algorithms.common.anchor import anchor_distance
from uavsearch.algorithms.common.normalizer import RunningNorm, standardize, unstandardize
from uavsearch.algorithms.common.team import (ActorWeights, TeamPolicy, apply_actors, apply_recurrent, has_memory,
                                               init_actors, normalises_actor_inputs, shares_actor)
from uavsearch.algorithms.common.imitation import with_imitation
from uavsearch.algorithms.common.trainer import (Trainer, actor_live, adam, curriculum_world, episode_metrics, gated,
                                                 initial_world_success, over_spec, own_world, pooled_reset, pooled_step,
                                                 pure_train)
from uavsearch.algorithms.mappo import losses
from uavsearch.algorithms.mappo.config import MAPPOConfig
from uavsearch.env.core import critic_inputs, reset, step
from uavsearch.env.dynamics import scale_actions
from uavsearch.networks.actors import Actor
from uavsearch.networks.entity import entity_torso
from uavsearch.networks.mlp import MLP
from uavsearch.networks.recurrent import Memory, RecurrentActor


class MAPPOState(NamedTuple):
    """Networks, optimisers, input statistics, the E environments, key and step counter."""

    actor: Any
    critic: Any
    opt_actor: Any
    opt_critic: Any
    norm: RunningNorm  # observations
    gnorm: RunningNorm  # global states
    vnorm: RunningNorm  # returns, with value_norm (the value's output is in their standard units)
    env: Any  # [E]
    obs: jax.Array  # [E, N, O]
    gstate: jax.Array  # [E, S]
    key: jax.Array
    step: jax.Array
    world: Any  # the Env trained in, on a family its pool of worlds [P] (left out of checkpoints: the trainer's own)
    world_index: Any = None  # on a family, the pooled world of each environment [E]
    world_success: Any = None  # with learnability sampling, each pooled world's recent success [P]
    memory: Any = None  # with memory gru, each searcher's Memory for its next step [E, N, ...]
    anchor: Any = None  # with anchor_weight, the actors the run started from (else None: no leaves)


class Rollout(NamedTuple):
    """One iteration's samples, [T, E, ...] (inputs as normalised at collection)."""

    obs: jax.Array  # [T, E, N, O]
    gstate: jax.Array  # [T, E, S]
    u: jax.Array  # [T, E, N, 2] pre-squash samples
    logp: jax.Array  # [T, E, N]
    value: jax.Array  # [T, E] the value's output (standard units with value_norm)
    advantage: jax.Array  # [T, E]
    returns: jax.Array  # [T, E]
    active: Any = None  # [T, E, N] on a family: the searchers of each step's world (None: every one)
    memory: Any = None  # [T, E, N, ...] with memory gru: the Memory each step was acted from


def make_actor(config, params) -> Actor:
    """One searcher's Gaussian (tanh-squashed) actor for the observations of `params`: an MLP torso, or with
    `actor="entity"` the entity torso (`networks/entity.py`); with `memory="gru"` a GRU core before the heads
    (`networks/recurrent.py`)."""
    torso = None
    if config.actor == "entity":
        torso = entity_torso(params, config.hidden)
    if has_memory(config):
        return RecurrentActor(hidden=config.hidden, torso=torso)
    return Actor(hidden=config.hidden, flows=0, torso=torso)


@over_spec
def make_trainer(config: MAPPOConfig, spec) -> Trainer:
    """Build the trainer of a config (env parameters from its scenario unless given)."""
    actor_mod, critic_mod = make_actor(config, spec), MLP((config.hidden, config.hidden), out=1)
    shared = shares_actor(config)
    e, t_len = config.num_envs, config.rollout_steps
    n_updates = config.steps // config.batch_steps * config.epochs * config.minibatches

    opt_actor = adam(config.lr_actor, config, n_updates, config.max_grad_norm)
    opt_critic = adam(config.lr_critic, config, n_updates, config.max_grad_norm)
    norm_obs = (lambda n, x: n(x)) if config.normalize_obs else (lambda n, x: x)
    norm_actor = norm_obs if normalises_actor_inputs(config) else (lambda n, x: x)
    env_reset = jax.vmap(reset, in_axes=(0, None))
    env_step = jax.vmap(step, in_axes=(0, 0, 0, None))
    family = config.family()  # (Family, "train") on a family's worlds, else None: one world
    recurrent = has_memory(config)
    anchored = config.anchor_weight > 0

    def act_dist(actor, obs_n, memory):
        """(next carries or None, the team's ActionDist) of one step of every environment."""
        if recurrent:
            return apply_recurrent(actor_mod, actor, obs_n, memory, shared)
        return None, apply_actors(actor_mod, actor, obs_n, shared)

    def replayed(actor, mb: Rollout):
        """(the ActionDist of a minibatch's samples, the minibatch with its leaves [B, ...]): sequences [B, L] are
        unrolled from the carry of their first step, then flattened to B L samples."""
        if not recurrent:
            return apply_actors(actor_mod, actor, mb.obs, shared), mb
        time_first = lambda x: jnp.swapaxes(x, 0, 1)  # noqa: E731
        _, dist = apply_recurrent(actor_mod, actor, time_first(mb.obs), jax.tree.map(time_first, mb.memory), shared,
                                  sequence=True)  # fmt: skip
        flat = lambda x: x.reshape((x.shape[0] * x.shape[1],) + x.shape[2:])  # noqa: E731 (some leaves are empty)
        return jax.tree.map(lambda x: flat(time_first(x)), dist), jax.tree.map(flat, mb._replace(memory=None))

    def value(params, gstate):
        return critic_mod.apply(params, gstate)[..., 0]

    def in_returns(vnorm, v):
        """The value's output in return units."""
        return unstandardize(vnorm, v) if config.value_norm else v

    def init(key: jax.Array, env) -> MAPPOState:
        k_env, k_actor, k_critic, k_run = jax.random.split(key, 4)
        if family is None:
            idx = None
            obs, env_state = env_reset(jax.random.split(k_env, e), env)
            gstate = jax.vmap(lambda s: critic_inputs(s, env)[0])(env_state)
        else:  # env: the pool of worlds (`trainer.training_env`)
            obs, env_state, idx, envs = pooled_reset(k_env, env, e)
            gstate = jax.vmap(lambda s, w: critic_inputs(s, w)[0])(env_state, envs)
        memory = Memory.fresh(obs.shape[:2], config.hidden) if recurrent else None
        first_memory = None if memory is None else jax.tree.map(lambda x: x[0], memory)  # the first environment's
        actor = init_actors(actor_mod, k_actor, obs[0], shared, first_memory)
        critic = critic_mod.init(k_critic, gstate[0])
        return MAPPOState(actor, critic, opt_actor.init(actor), opt_critic.init(critic), RunningNorm.create(obs.shape[-1]),
                          RunningNorm.create(gstate.shape[-1]), RunningNorm.create(1), env_state, obs, gstate, k_run, jnp.zeros((), jnp.int32),
                          own_world(env), idx, initial_world_success(config, env), memory,
                          actor if anchored else None)  # fmt: skip

    def collect(ts: MAPPOState, _):
        """One step of the E environments."""
        key, k_act, k_env = rng.split(ts.key, 3)
        obs_n, g_n = norm_actor(ts.norm, ts.obs), norm_obs(ts.gnorm, ts.gstate)
        h, dist = act_dist(ts.actor, obs_n, ts.memory)
        u, logp = dist.pre_squash(rng.normal(k_act, dist.mean.shape))
        v = value(ts.critic, g_n)
        world = curriculum_world(config, ts.world, ts.step)
        if family is None:
            idx, active = None, None
            obs, env_state, reward, term, trunc, info = env_step(rng.split(k_env, e), ts.env,
                                                                 scale_actions(jnp.tanh(u), world), world)  # fmt: skip
        else:
            obs, env_state, reward, term, trunc, info, idx, active, won = pooled_step(k_env, ts.env, jnp.tanh(u), world,
                                                                                      ts.world_index, ts.world_success)  # fmt: skip
            ts = ts._replace(world_success=won)
        final_v = in_returns(ts.vnorm, value(ts.critic, norm_obs(ts.gnorm, info["final_global_state"])))
        norm = ts.norm.update(ts.obs) if config.normalize_obs else ts.norm
        gnorm = ts.gnorm.update(ts.gstate) if config.normalize_obs else ts.gnorm
        sample = (obs_n, g_n, u, logp, v, reward, term, trunc, final_v, active, ts.memory)
        memory = ts.memory.after(h, jnp.tanh(u), (term | trunc)[:, None]) if recurrent else None  # a start after an end
        ts = ts._replace(norm=norm, gnorm=gnorm, env=env_state, obs=obs, gstate=info["global_state"], key=key,
                         step=ts.step + e, world_index=idx, memory=memory)  # fmt: skip
        return ts, (sample, episode_metrics(reward, term | trunc, info))

    def learn(ts: MAPPOState, ro: Rollout, key) -> tuple[MAPPOState, dict]:
        """Epochs of shuffled minibatches over the flattened [T E] samples, or with memory over the rollout's
        sequences [T / L E, L]: each environment's T steps cut into chunks of L = seq_len."""
        if recurrent:
            l_len = config.seq_len
            chunks = lambda x: jnp.swapaxes(x.reshape((t_len // l_len, l_len) + x.shape[1:]), 1, 2)  # noqa: E731
            flat = jax.tree.map(lambda x: chunks(x).reshape((-1, l_len) + x.shape[2:]), ro)
        else:
            flat = jax.tree.map(lambda x: x.reshape((t_len * e,) + x.shape[2:]), ro)
        count = jax.tree.leaves(flat)[0].shape[0]  # samples, or sequences
        vnorm = ts.vnorm
        size = count // config.minibatches
        live = actor_live(config, ts.step)

        def loss_fn(params, mb: Rollout, key):
            actor, critic = params
            dist, mb = replayed(actor, mb)
            logp = dist.pre_squash_log_prob(mb.u)
            adv = (mb.advantage - mb.advantage.mean()) / (mb.advantage.std() + 1e-8)
            pi = losses.surrogate_loss(logp, mb.logp, adv, config.clip, mb.active)
            ent = losses.masked_mean(losses.squashed_entropy(key, dist), mb.active)
            target = standardize(vnorm, mb.returns) if config.value_norm else mb.returns
            v = losses.value_loss(value(critic, mb.gstate), mb.value, target, config.value_clip)
            aux = (pi, v, ent, losses.masked_mean(jnp.abs(logp - mb.logp), mb.active))
            loss = pi - config.entropy_coef * ent + v
            if not anchored:
                return loss, aux
            start = apply_actors(actor_mod, ts.anchor, mb.obs, shared)  # memory none: the same samples
            pull = anchor_distance(dist.mode(), start.mode(), mb.active)
            return loss + config.anchor_weight * pull, (*aux, pull)

        def minibatch(carry, xs):
            actor, critic, oa, oc = carry
            idx, key = xs
            mb = jax.tree.map(lambda x: x[idx], flat)
            (_, aux), (ga, gc) = jax.value_and_grad(loss_fn, has_aux=True)((actor, critic), mb, key)
            ua, oa = opt_actor.update(ga, oa, actor)
            uc, oc = opt_critic.update(gc, oc, critic)
            return (optax.apply_updates(actor, gated(ua, live)), optax.apply_updates(critic, uc), oa, oc), aux

        def epoch(carry, k):
            k_perm, k_ent = jax.random.split(k)
            perm = jax.random.permutation(k_perm, count).reshape(config.minibatches, size)
            return jax.lax.scan(minibatch, carry, (perm, jax.random.split(k_ent, config.minibatches)))

        carry = (ts.actor, ts.critic, ts.opt_actor, ts.opt_critic)
        (actor, critic, oa, oc), aux = jax.lax.scan(epoch, carry, jax.random.split(key, config.epochs))
        means = [jnp.mean(x) for x in aux]
        ts = ts._replace(actor=actor, critic=critic, opt_actor=oa, opt_critic=oc)
        names = ["losses/actor", "losses/value", "losses/entropy", "losses/logp_change", "losses/anchor"]
        return ts, dict(zip(names, means))  # losses/anchor only when anchored

    def iteration(ts: MAPPOState, _):
        """Collect T steps of E environments, compute GAE, learn."""
        ts, (samples, metrics) = jax.lax.scan(collect, ts, None, length=t_len)
        obs_n, g_n, u, logp, v, reward, term, trunc, final_v, active, memory = samples
        last_v = in_returns(ts.vnorm, value(ts.critic, norm_obs(ts.gnorm, ts.gstate)))
        v_ret = in_returns(ts.vnorm, v)
        next_v = jnp.concatenate([v_ret[1:], last_v[None]], 0)
        next_v = jnp.where(term, 0.0, jnp.where(trunc, final_v, next_v))
        adv, ret = losses.gae(reward, v_ret, next_v, term | trunc, config.gamma, config.gae_lambda)
        if config.value_norm:  # the statistics take this iteration's returns before the value learns them
            ts = ts._replace(vnorm=ts.vnorm.update(ret[..., None]))
        key, k_learn = jax.random.split(ts.key)
        ts, loss_metrics = learn(ts._replace(key=key), Rollout(obs_n, g_n, u, logp, v, adv, ret, active, memory), k_learn)
        return ts, {**metrics, **loss_metrics, "updated": jnp.ones((), bool)}

    def run(ts: MAPPOState, n: int) -> tuple[MAPPOState, dict]:
        """n environment steps (n a multiple of num_envs * rollout_steps) as n / that iterations."""
        if n % config.batch_steps:
            raise ValueError(f"n={n} environment steps must be a multiple of {config.batch_steps}")
        return jax.lax.scan(iteration, ts, None, length=n // config.batch_steps)

    def update(ts: MAPPOState, key: jax.Array) -> tuple[MAPPOState, dict]:
        """One iteration (collection and learning): PPO has no update without its rollout."""
        del key
        return iteration(ts, None)

    def weights(ts: MAPPOState) -> ActorWeights:
        return ActorWeights(ts.actor, ts.norm)

    def set_weights(ts: MAPPOState, w: ActorWeights) -> MAPPOState:
        """The state with these actors and statistics; set actors (the imitated ones) become the anchor too."""
        return ts._replace(actor=w.actor, norm=w.norm, anchor=w.actor if anchored else None)

    policy = TeamPolicy(make_actor, config, None, spec.n_agents)
    return with_imitation(Trainer(init, run, update, weights, policy, config, None), set_weights)


def make_train(config: MAPPOConfig, env_params=None):
    """The pure `train(key) -> (state, metrics)` of a config."""
    return pure_train(make_trainer(config, env_params), config.steps)
