"""MAPPO and MADDPG: their maths by hand, their config checks, and MAPPO learning on a reduced budget.

The trainer contract (seeds, one compilation, resume, vmap) is tests/algorithms/test_contract.py.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavsearch.algorithms.maddpg import losses as ddpg
from uavsearch.algorithms.maddpg.config import MADDPGConfig
from uavsearch.algorithms.maddpg.train import make_train as make_maddpg_train
from uavsearch.algorithms.maddpg.train import make_trainer as make_maddpg_trainer
from uavsearch.algorithms.mappo import losses as ppo
from uavsearch.algorithms.mappo.config import MAPPOConfig
from uavsearch.algorithms.mappo.train import make_train as make_mappo_train
from uavsearch.algorithms.mappo.train import make_trainer as make_mappo_trainer
from uavsearch.networks.actors import ActionDist
from tests.helpers import assert_learns_clearly_above_random

TINY_PPO = MAPPOConfig(steps=240, num_envs=4, rollout_steps=20, epochs=2, minibatches=2, hidden=16,
                       eval_every=80, eval_episodes=2)  # fmt: skip
TINY_DDPG = MADDPGConfig(steps=120, buffer_size=400, batch_size=16, hidden=16, eval_every=60, eval_episodes=2)
CASES = {"mappo": (TINY_PPO, make_mappo_trainer, make_mappo_train),
         "maddpg": (TINY_DDPG, make_maddpg_trainer, make_maddpg_train)}  # fmt: skip


def test_gae_equals_a_python_loop_with_terminations_and_truncations():
    rng = np.random.default_rng(0)
    t_len, envs, gamma, lam = 30, 3, 0.95, 0.9
    reward, value = rng.normal(size=(t_len, envs)), rng.normal(size=(t_len, envs))
    term, trunc = rng.random((t_len, envs)) < 0.1, rng.random((t_len, envs)) < 0.1
    trunc &= ~term
    final_v, last_v = rng.normal(size=(t_len, envs)), rng.normal(size=envs)
    # what each step bootstraps from: 0 after a termination, the true final state's value after a truncation
    next_v = np.where(term, 0.0, np.where(trunc, final_v, np.concatenate([value[1:], last_v[None]])))
    adv, ret = ppo.gae(jnp.asarray(reward), jnp.asarray(value), jnp.asarray(next_v), jnp.asarray(term | trunc), gamma, lam)
    expect = np.zeros((t_len, envs))
    for e in range(envs):
        running = 0.0
        for t in reversed(range(t_len)):
            if term[t, e]:
                delta, running = reward[t, e] - value[t, e], 0.0
            elif trunc[t, e]:
                delta, running = reward[t, e] + gamma * final_v[t, e] - value[t, e], 0.0
            else:
                nv = value[t + 1, e] if t + 1 < t_len else last_v[e]
                delta = reward[t, e] + gamma * nv - value[t, e]
            running = delta + gamma * lam * running
            expect[t, e] = running
    np.testing.assert_allclose(np.asarray(adv), expect, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(np.asarray(ret), expect + value, rtol=1e-5, atol=1e-5)


def test_ppo_clipped_surrogate_value_loss_and_entropy_by_hand():
    # ratios 1.5 and 0.5; advantages 2 and -1; eps 0.2: min(3, 2.4) = 2.4 and min(-0.5, -0.8) = -0.8
    logp_old = jnp.zeros((2, 1))
    logp_new = jnp.log(jnp.array([[1.5], [0.5]]))
    assert float(ppo.surrogate_loss(logp_new, logp_old, jnp.array([2.0, -1.0]), 0.2)) == pytest.approx(-(2.4 - 0.8) / 2)
    # inside the clip range the surrogate is plain rho A
    assert float(ppo.surrogate_loss(jnp.log(jnp.array([[1.1]])), jnp.zeros((1, 1)), jnp.array([3.0]), 0.2)) == pytest.approx(-3.3)
    # V 1.5 (old 1.0, R 2): max(0.25, (1.2 - 2)^2 = 0.64); V 0.5 (old 1.0, R 0): max(0.25, 0.8^2 = 0.64)
    v = ppo.value_loss(jnp.array([1.5, 0.5]), jnp.array([1.0, 1.0]), jnp.array([2.0, 0.0]), 0.2)
    assert float(v) == pytest.approx(0.5 * 0.64)
    # the squashed entropy: with std 0.01 at 0, tanh is the identity and it is the Gaussian's,
    # 0.5 ln(2 pi e 1e-4) per dimension; with std e^2 it stays below the uniform's ln 2 per dimension
    n = 20_000
    small = ActionDist(jnp.zeros((n, 2)), jnp.full((n, 2), math.log(0.01)), *_no_flows(n))
    h = float(jnp.mean(ppo.squashed_entropy(jax.random.PRNGKey(0), small)))
    assert h == pytest.approx(2 * 0.5 * math.log(2 * math.pi * math.e * 1e-4), abs=0.02)
    wide = ActionDist(jnp.zeros((n, 2)), jnp.full((n, 2), 2.0), *_no_flows(n))
    assert float(jnp.mean(ppo.squashed_entropy(jax.random.PRNGKey(0), wide))) < 2 * math.log(2.0)


def _no_flows(n):
    return jnp.zeros((n, 0, 2)), jnp.zeros((n, 0, 2)), jnp.zeros((n, 0))


def test_maddpg_target_and_actor_loss_by_hand():
    y = ddpg.td_target(jnp.array([1.0, 2.0, 0.5]), jnp.array([False, True, False]), jnp.array([3.0, 5.0, -1.0]), 0.9)
    np.testing.assert_allclose(np.asarray(y), [1.0 + 0.9 * 3.0, 2.0, 0.5 - 0.9])  # termination stops bootstrapping
    pol, rep = jnp.full((1, 3, 2), 7.0), jnp.arange(6.0).reshape(1, 3, 2)
    mixes = np.asarray(ddpg.own_action_mixes(pol, rep))  # [3, 1, 3, 2]
    for i in range(3):
        for j in range(3):
            np.testing.assert_array_equal(mixes[i, 0, j], [7.0, 7.0] if i == j else np.asarray(rep[0, j]))
    assert float(ddpg.actor_loss(jnp.array([[1.0, 3.0], [2.0, 4.0]]))) == pytest.approx(-(2.0 + 3.0))


def test_maddpg_actor_gradient_reaches_only_its_own_actions():
    """d loss / d mu_j through mix i is zero for i != j: searcher j's actor learns from its own term."""
    rep = jnp.zeros((1, 3, 2))

    def loss(pol):  # a critic that sums every searcher's first action dimension
        mixes = ddpg.own_action_mixes(pol, rep)
        return ddpg.actor_loss(jnp.sum(mixes[..., 0], -1) * jnp.array([1.0, 10.0, 100.0])[:, None])

    g = np.asarray(jax.grad(loss)(jnp.ones((1, 3, 2))))
    np.testing.assert_allclose(g[0, :, 0], [-1.0, -10.0, -100.0])
    assert not g[0, :, 1].any()


def test_mappo_budget_must_split_into_iterations():
    with pytest.raises(ValueError, match="steps=1234 must be a multiple of num_envs"):
        MAPPOConfig(steps=1234).validate()
    with pytest.raises(ValueError, match="minibatches=3"):
        MAPPOConfig(minibatches=3).validate()
    with pytest.raises(ValueError, match="noise_std=-0.1"):
        MADDPGConfig(noise_std=-0.1).validate()


def test_mappo_anchor_is_checked_and_needs_memory_none():
    with pytest.raises(ValueError, match="anchor_weight=-0.5"):
        MAPPOConfig(anchor_weight=-0.5).validate()
    with pytest.raises(ValueError, match="anchor_weight=0.4 pulls towards the start step by step: it needs memory"):
        MAPPOConfig(anchor_weight=0.4, memory="gru").validate()


def _anchored_ppo(weight: float):
    return make_mappo_trainer(dataclasses.replace(TINY_PPO, anchor_weight=weight))


def test_the_mappo_anchor_is_a_copy_of_the_start_actors_and_absent_at_weight_zero():
    """Traced only: the default state has no anchor leaves (its checkpoints are unchanged); an anchored one holds
    one more copy of the actors."""
    key = jax.random.PRNGKey(0)
    plain = jax.eval_shape(make_mappo_trainer(TINY_PPO).init, key)
    anchored = jax.eval_shape(_anchored_ppo(0.4).init, key)
    assert plain.anchor is None
    assert len(jax.tree.leaves(anchored)) == len(jax.tree.leaves(plain)) + len(jax.tree.leaves(plain.actor))
    assert jax.tree.structure(anchored.anchor) == jax.tree.structure(anchored.actor)


@pytest.mark.slow
def test_an_anchored_mappo_actor_stays_nearer_its_start_and_the_anchor_never_moves():
    from uavsearch.algorithms.common.team import apply_actors, normalises_actor_inputs, shares_actor
    from uavsearch.algorithms.common.trainer import jit_run
    from uavsearch.algorithms.mappo.train import make_actor
    from tests.helpers import leaves_equal

    key = jax.random.PRNGKey(0)
    trainer, plain = _anchored_ppo(100.0), make_mappo_trainer(TINY_PPO)
    start = trainer.init(key)
    assert leaves_equal(start.anchor, start.actor)
    ts, metrics = jit_run(trainer)(start, TINY_PPO.steps)
    free, _ = jit_run(plain)(plain.init(key), TINY_PPO.steps)
    assert leaves_equal(ts.anchor, start.actor) and not leaves_equal(ts.actor, start.actor)
    pull = np.asarray(metrics["losses/anchor"])
    assert np.all(np.isfinite(pull)) and pull.max() > 0
    actor = make_actor(TINY_PPO, TINY_PPO.make_env_params())
    obs = ts.norm(start.obs) if normalises_actor_inputs(TINY_PPO) else start.obs  # as the actors read them

    def drift(params):
        mode = lambda p: apply_actors(actor, p, obs, shares_actor(TINY_PPO)).mode()  # noqa: E731
        return float(jnp.mean((mode(params) - mode(start.actor)) ** 2))

    assert drift(ts.actor) < 0.5 * drift(free.actor)


@pytest.mark.slow
def test_mappo_learns_clearly_above_random_on_a_reduced_budget():
    """100,000 environment steps of MAPPO on S0 against the evasive evader (a few seconds of training)."""
    assert_learns_clearly_above_random(make_mappo_trainer(MAPPOConfig(steps=100_000)))


def test_mappo_value_learns_standardised_returns():
    """With value_norm (the default) the return statistics take every iteration's returns, and
    standardize / unstandardize invert each other with them."""
    from uavsearch.algorithms.common.normalizer import RunningNorm, standardize, unstandardize

    returns = jnp.array([[3.0], [5.0], [10.0], [-2.0]])
    norm = RunningNorm.create(1).update(returns)
    z = standardize(norm, returns)
    np.testing.assert_allclose([float(z.mean()), float(z.std())], [0.0, 1.0], atol=1e-5)
    np.testing.assert_allclose(unstandardize(norm, z), returns, rtol=1e-5)
    assert TINY_PPO.value_norm
    state, _ = jax.jit(make_mappo_train(TINY_PPO))(jax.random.PRNGKey(0))
    assert int(state.vnorm.count) == TINY_PPO.steps  # one return per team step, three iterations of 80
    assert all(bool(jnp.all(jnp.isfinite(x))) for x in jax.tree.leaves(state.critic))


def test_a_run_is_evaluated_with_the_observation_and_actions_it_trained_with(tmp_path):
    """A policy trained with an observation extra and the thrust mapping gets both in another scenario's parameters."""
    from uavsearch.algorithms.common.runner import train_run
    from uavsearch.algorithms.registry import resolve
    from uavsearch.env import make, reset

    config = dataclasses.replace(TINY_PPO, env_set=("obs_time=true", "accel_action=thrust"))
    train_run(make_mappo_trainer(config), tmp_path / "run", 0, progress=False, tensorboard=False)
    params, policy = resolve(str(tmp_path / "run"), make("S3"))
    assert params.obs_time and params.accel_action == "thrust" and params.random_obstacles is not None
    obs, _ = reset(jax.random.PRNGKey(0), params)
    actions, _ = policy.act(jax.random.PRNGKey(1), obs, policy.init(jax.random.PRNGKey(2)))
    assert actions.shape == (3, 2) and bool(jnp.all(jnp.isfinite(actions)))
