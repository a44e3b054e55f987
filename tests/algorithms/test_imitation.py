"""Imitation of the heuristic (DAgger) and the actor warm-up, at the tiny size of tests/helpers.py.

The imitated actors are checked against the heuristic on episodes the heuristic flies itself, rolled
out here step by step (not with the imitation's own collection), and the warm-up by comparing actor
and critic parameters before and after runs of the trainer.
"""

from __future__ import annotations

import dataclasses
import json
import shutil

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from tests.helpers import RESET, STEP, leaves_equal, tiny_config
from uavsearch.algorithms.common import checkpoint
from uavsearch.algorithms.common.runner import train_run
from uavsearch.algorithms.common.team import apply_actors, normalises_actor_inputs, shares_actor
from uavsearch.algorithms.heuristic.policy import make_heuristic
from uavsearch.algorithms.registry import TRAINERS, load_run, make_config
from uavsearch.env.dynamics import unscale_actions

# enough labels and updates that the imitated actors land far inside the 0.4 bound on any CPU: at 320 steps and
# 800 updates a round, NGASAC's ratio was 0.54 on one machine (XLA's rounding differs between CPUs and compounds
# over the updates) where the bound was met on another; at these sizes every algorithm's is 0.04-0.10 there
SMALL = {"imitation": "dagger", "imitation_rounds": 2, "imitation_steps": 960, "imitation_updates": 2400}


def _trainer(algo: str, **fields):
    cfg = dataclasses.replace(tiny_config(algo), **fields)
    return TRAINERS[algo][1](cfg)


def heuristic_samples(params, steps: int = 150):
    """(observations [S, N, O], the heuristic's unit actions [S, N, 2]) along one heuristic episode."""
    policy = make_heuristic(params)
    obs, state = RESET(jax.random.PRNGKey(11), params)
    carry, act = policy.init(None), jax.jit(policy.act)
    out_obs, out_act = [], []
    for t in range(steps):
        actions, carry = act(None, obs, carry)
        out_obs.append(np.asarray(obs))
        out_act.append(np.asarray(unscale_actions(actions, params)))
        obs, state, _, term, trunc, _ = STEP(jax.random.PRNGKey(t), state, actions, params)
        if bool(term | trunc):
            break
    return jnp.asarray(np.stack(out_obs)), jnp.asarray(np.stack(out_act))


def _action_error(trainer, weights, obs, target, active=None) -> float:
    """(mean squared error of the actors' mode against target, over the `active` [B, N] searchers if given; dist)."""
    x = weights.norm(obs) if normalises_actor_inputs(trainer.config) else obs
    module = trainer.policy.make_actor(trainer.config, trainer.env_params)
    dist = apply_actors(module, weights.actor, x, shares_actor(trainer.config))
    squared = np.asarray((dist.mode() - target) ** 2)
    return float(np.mean(squared if active is None else squared[active])), dist


def check_imitation(algo: str, tmp_path=None):
    """The imitated actors' actions are far nearer the heuristic's than the initial actors', the spread
    starts at imitation_std, and the initialisation is a pure function of the seed. With a tmp_path,
    a run from it also logs and keeps the imitated actors at step 0."""
    plain, imitating = _trainer(algo), _trainer(algo, **SMALL)
    key = jax.random.PRNGKey(0)
    obs, target = heuristic_samples(plain.env_params)
    before, _ = _action_error(plain, plain.weights(plain.init(key)), obs, target)
    state = imitating.init(key)
    after, dist = _action_error(imitating, imitating.weights(state), obs, target)
    assert after < 0.4 * before, (before, after)
    if hasattr(dist, "log_std"):
        np.testing.assert_allclose(np.mean(np.asarray(dist.clamped_log_std())), np.log(0.3), atol=0.15)
    assert leaves_equal(state, imitating.init(key))
    assert not leaves_equal(imitating.weights(state), imitating.weights(imitating.init(jax.random.PRNGKey(1))))
    if tmp_path is not None:
        train_run(imitating, tmp_path, 0, progress=False, tensorboard=False, stop_after=imitating.config.eval_every)
        first = json.loads((tmp_path / "metrics.jsonl").read_text().splitlines()[0])
        assert first["step"] == 0 and "eval/success_rate" in first
        for which in ("top/step_0", "start"):  # a candidate, and the start that reports compare against
            saved = checkpoint.load(tmp_path / "checkpoints" / which, imitating.weights(state))[0]
            assert leaves_equal(saved, imitating.weights(state))
        assert leaves_equal(load_run(f"{tmp_path}:start")[1], imitating.weights(state))
        shutil.rmtree(tmp_path / "checkpoints" / "last")  # stopped before its first checkpoint: it starts anew
        train_run(imitating, tmp_path, 0, progress=False, tensorboard=False, stop_after=imitating.config.eval_every)
        steps = [json.loads(line)["step"] for line in (tmp_path / "metrics.jsonl").read_text().splitlines()]
        assert steps == [0, imitating.config.eval_every]


# NGASAC's is slow (the same imitation as MAPPO's through `with_imitation`, with the flow actor): 20-26 s
@pytest.mark.parametrize("algo", ["mappo", pytest.param("ngasac", marks=pytest.mark.slow)])
def test_dagger_actors_act_like_the_heuristic(algo, tmp_path):
    check_imitation(algo, tmp_path if algo == "mappo" else None)


@pytest.mark.slow
def test_dagger_deterministic_actors_act_like_the_heuristic():
    check_imitation("maddpg")


def _actor(trainer, state):
    return trainer.weights(state).actor


def _critic(state):
    return state.critic if hasattr(state, "critic") else state.learner.critic


# held, then moved, in two equal chunks of the run loop: one compilation of it
@pytest.mark.parametrize("algo, warmup, after", [("mappo", 2000, 4000), ("masac", 108, 216)])
def test_actor_warmup_holds_the_actors_while_the_critic_learns(algo, warmup, after):
    trainer = _trainer(algo, actor_warmup=warmup)
    run = jax.jit(trainer.run, static_argnums=1)
    start = trainer.init(jax.random.PRNGKey(0))
    held, _ = run(start, warmup)
    assert leaves_equal(_actor(trainer, held), _actor(trainer, start))
    assert not leaves_equal(_critic(held), _critic(start))
    if hasattr(held, "learner"):  # SAC's temperature is held with the actors
        assert leaves_equal(held.learner.log_alpha, start.learner.log_alpha)
    moved, _ = run(held, after - warmup)
    assert not leaves_equal(_actor(trainer, moved), _actor(trainer, start))


def test_imitation_fields_are_checked_by_name():
    with pytest.raises(ValueError, match="imitation=.bc. is unknown; valid: none, dagger"):
        make_config("mappo", imitation="bc")
    with pytest.raises(ValueError) as e:
        make_config("ngasac", imitation_rounds=0, actor_warmup=-1, imitation_std=0.0)
    for text in ("imitation_rounds=0 must be > 0", "actor_warmup=-1 must be >= 0", "imitation_std=0.0 must be > 0"):
        assert text in str(e.value)


@pytest.mark.parametrize("algo", ["mappo", "ngasac", "maddpg"])  # the three trainers (the SAC variants share one)
def test_a_policy_loads_with_the_imitated_actors_shapes_without_tracing_the_imitation(algo):
    """`registry.weights_shape` reads the acting weights' shapes from the trainer without its imitation start
    (what `evaluate` of an imitation-started policy no longer traces): they are the imitating trainer's."""
    from uavsearch.algorithms.registry import weights_shape

    imitating = _trainer(algo, **SMALL)
    full = imitating.weights(jax.eval_shape(imitating.init, jax.random.PRNGKey(3)))
    bare = weights_shape(imitating.config, 3)
    assert jax.tree.structure(bare) == jax.tree.structure(full)
    assert [(x.shape, x.dtype) for x in jax.tree.leaves(bare)] == [(x.shape, x.dtype) for x in jax.tree.leaves(full)]


def test_dagger_on_a_family_imitates_each_worlds_heuristic_over_its_own_searchers():
    """On a family the imitation flies the pooled worlds and labels each observation with its own world's heuristic.

    One round of one step of the imitation's 16 environments (its first round flies the heuristic), rebuilt here
    by hand from its key: the pooled reset's observations, each labelled by the heuristic of the world it was
    drawn in. Fitted on those 16 observations alone, the imitated actor must land on those labels over each
    world's searchers, far nearer than the untrained actor and than the labels of one world's heuristic for all.
    (A learning check on fresh episodes of the pool's smallest and largest team was tried at this size: its error
    ratio to the untrained actor's ranged 0.10-0.59 over init keys 0-3 on one machine, a test of luck.)"""
    from uavsearch.algorithms.common import imitation
    from uavsearch.algorithms.common.imitation import imitation_loss
    from uavsearch.algorithms.common.trainer import pick_worlds, pooled_reset

    fields = dict(scenario="family:train", actor="entity", world_pool=8, hidden=16, num_envs=2, rollout_steps=50,
                  steps=1000, eval_every=1000)  # fmt: skip
    one_step = dict(imitation="dagger", imitation_rounds=1, imitation_steps=imitation.ENVS, imitation_updates=600)
    plain, imitating = (TRAINERS["mappo"][1](make_config("mappo", **f)) for f in (fields, {**fields, **one_step}))
    key = jax.random.PRNGKey(0)
    weights = plain.weights(jax.jit(plain.init)(key)), imitating.weights(jax.jit(imitating.init)(key))
    pool = plain.env
    k_env = jax.random.split(jax.random.fold_in(key, imitation.STREAM), 3)[0]
    obs, _, idx, worlds_of = jax.jit(pooled_reset, static_argnums=2)(k_env, pool, imitation.ENVS)

    def labels(world, o):  # the heuristic of `world` at a fresh episode's first observation, in the actors' units
        heuristic = make_heuristic(world)
        actions, _ = heuristic.act(None, o, heuristic.init(None))
        return unscale_actions(actions, world)

    own = jax.jit(jax.vmap(labels))(worlds_of, obs)
    first = pick_worlds(pool, jnp.zeros_like(idx))  # one world's heuristic for every environment
    other = jax.jit(jax.vmap(labels))(first, obs)
    active = np.asarray(worlds_of.world.active)
    sizes = active.sum(-1)
    assert len(set(sizes.tolist())) > 1 and len(set(np.asarray(idx).tolist())) > 2  # several worlds and teams

    untrained, imitated, to_other = (_action_error(plain, w, obs, target, active)[0]  # over each world's own searchers
                                     for w, target in ((weights[0], own), (weights[1], own), (weights[1], other)))
    module = plain.policy.make_actor(plain.config, plain.env_params)
    assert imitated < 0.1 * untrained and imitated < 0.1 * to_other, (untrained, imitated, to_other)
    # the loss's mask by hand: an absent searcher's error does not count
    o = jnp.zeros((3, 2, obs.shape[-1])).at[:, 0].set(obs[:3, 0])
    far = jnp.full((3, 2, 2), 5.0).at[:, 0].set(own[:3, 0])
    loss = jax.jit(lambda actor, o, t, a: imitation_loss(module, True, actor, o, t, 0.0, a))
    masked = loss(weights[1].actor, o, far, jnp.asarray([[True, False]] * 3))
    dist = apply_actors(module, weights[1].actor, o[:, :1], True)
    by_hand = np.mean((np.asarray(dist.mode()) - np.asarray(own[:3, :1])) ** 2) + np.mean(
        np.asarray(dist.clamped_log_std()) ** 2)
    np.testing.assert_allclose(float(masked), by_hand, rtol=1e-5)
