"""The off-policy trainers on a family of worlds: the SAC family's joint log-density, critics' inputs and entropy
goal count the active searchers only, and MADDPG trains there too (the run loop's side:
test_family_training.py)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavsearch import rng
from uavsearch.algorithms.registry import TRAINERS, make_config
from uavsearch.algorithms.sac import losses
from uavsearch.algorithms.sac.networks import make_networks
from uavsearch.env.observation import GraphObs, ObsLayout, searchers_present
from uavsearch.networks.flows import squashed_sample


def _team(n_agents: int, o: int, active: np.ndarray, seed: int = 0) -> jnp.ndarray:
    """Team observations [B, N, O] with the inactive searchers' zero, as the environment gives them."""
    obs = np.random.default_rng(seed).uniform(-1.0, 1.0, (active.shape[0], n_agents, o))
    return jnp.asarray(np.where(active[..., None], obs, 0.0), jnp.float32)


ACTIVE = np.array([[1, 1, 0, 0], [1, 1, 1, 1], [1, 0, 1, 0]], bool)  # three transitions of four slots


def test_the_joint_log_density_sums_the_active_searchers_own():
    config = make_config("ngasac", actor="entity", scenario="family:train", world_pool=4)
    spec = config.make_env_params()
    nets = make_networks(config, spec)
    obs = _team(4, ObsLayout.of(spec).size, ACTIVE)  # four slots of the family's observations
    params = nets.actor.init(jax.random.PRNGKey(1), obs[0, 0])
    key = jax.random.PRNGKey(2)
    _, joint = jax.jit(nets.sample)(key, params, obs, jnp.asarray(ACTIVE))
    eps = rng.normal(key, obs.shape[:-1] + (2,))  # the draws of the [B, N, D] layout
    own = [squashed_sample(eps[:, i], *nets.actor.apply(params, obs[:, i]))[1] for i in range(4)]  # [B] each
    by_hand = np.sum(np.where(ACTIVE, np.stack([np.asarray(x) for x in own], -1), 0.0), -1)
    np.testing.assert_allclose(np.asarray(joint), by_hand, rtol=1e-5, atol=1e-5)
    _, every = jax.jit(nets.sample)(key, params, obs)
    np.testing.assert_allclose(np.asarray(every), np.sum([np.asarray(x) for x in own], 0), rtol=1e-5, atol=1e-5)


def test_the_entropy_goal_is_two_per_active_searcher():
    assert losses.target_entropy(3) == -6.0
    np.testing.assert_array_equal(np.asarray(losses.target_entropy(4, jnp.asarray(ACTIVE))), [-4.0, -8.0, -4.0])
    logp, goal = jnp.asarray([1.0, -2.0, 0.5]), jnp.asarray([-4.0, -8.0, -4.0])
    by_hand = -np.exp(0.3) * np.mean([1.0 - 4.0, -2.0 - 8.0, 0.5 - 4.0])
    np.testing.assert_allclose(float(losses.alpha_loss(jnp.asarray(0.3), logp, goal)), by_hand, rtol=1e-6)


def _graph(active: np.ndarray, seed: int, f: int = 21, k: int = 4) -> GraphObs:
    """A batch of graph inputs with the inactive searchers' self blocks zero."""
    r = np.random.default_rng(seed)
    b, n = active.shape
    searchers = np.where(active[..., None], r.uniform(-1, 1, (b, n, f)), 0.0)
    return GraphObs(jnp.asarray(searchers, jnp.float32), jnp.asarray(r.uniform(-1, 1, (b, n, k, 2)), jnp.float32),
                    jnp.ones((b, n, k), bool), jnp.asarray(r.uniform(-1, 1, (b, f)), jnp.float32),
                    jnp.asarray(r.uniform(size=b) < 0.5))  # fmt: skip


@pytest.mark.parametrize("algo", ["ngasac", "masac"])
def test_the_critic_reads_neither_an_inactive_searchers_action_nor_its_obstacles(algo):
    family = make_config(algo, scenario="family:train", world_pool=4)
    nets = make_networks(family, family.make_env_params())
    o = 9
    obs, graph = _team(4, o, ACTIVE), _graph(ACTIVE, 0)
    act = jnp.asarray(np.random.default_rng(3).uniform(-1, 1, (3, 4, 2)), jnp.float32)
    third = jnp.ones((3, 4), bool) if nets.pooled else graph  # MASAC's set critic reads who is present instead
    params = nets.critic.init({"params": jax.random.PRNGKey(0), "dropout": jax.random.PRNGKey(1)},
                              obs.reshape(3, -1), act.reshape(3, -1), third)  # fmt: skip
    q = jax.jit(nets.q)
    active = jnp.asarray(ACTIVE)
    base = q(params, obs, act, graph, None, active)
    other_act = jnp.where(active[..., None], act, 0.7)
    other_obstacles = graph._replace(obstacles=jnp.where(active[..., None, None], graph.obstacles, 0.3))
    np.testing.assert_array_equal(np.asarray(q(params, obs, other_act, graph, None, active)), np.asarray(base))
    np.testing.assert_array_equal(np.asarray(q(params, obs, act, other_obstacles, None, active)), np.asarray(base))
    # without the mask the same changes do reach the value: the check above can fail
    assert not np.allclose(np.asarray(q(params, obs, other_act, graph)), np.asarray(q(params, obs, act, graph)))
    if algo == "ngasac":
        one_world = make_networks(make_config(algo), make_config(algo).make_env_params())
        assert not one_world.critic.critic.masked and nets.critic.critic.masked
        unmasked = jax.jit(one_world.q)
        assert not np.allclose(np.asarray(unmasked(params, obs, act, other_obstacles)),
                               np.asarray(unmasked(params, obs, act, graph)))  # fmt: skip
        full = np.ones_like(ACTIVE)
        g_full = _graph(full, 4)
        np.testing.assert_allclose(np.asarray(q(params, obs, act, g_full, None, jnp.asarray(full))),
                                   np.asarray(unmasked(params, obs, act, g_full)), rtol=1e-6, atol=1e-6)  # fmt: skip


def test_searchers_present_reads_the_environments_zero_blocks():
    from uavsearch.algorithms.common.trainer import training_env

    config = make_config("ngasac", scenario="family:train", actor="entity", world_pool=8)
    pool = training_env(config, config.make_env_params())
    from uavsearch.env.core import reset

    obs, _ = jax.jit(jax.vmap(reset))(jax.random.split(jax.random.PRNGKey(0), 8), pool)
    np.testing.assert_array_equal(np.asarray(searchers_present(obs)), np.asarray(pool.world.active))
    assert 0 < np.asarray(pool.world.active).sum() < 8 * 6  # the pool mixes team sizes


def test_maddpg_with_an_entity_actor_trains_on_a_family_with_learnability_sampling():
    config = make_config("maddpg", scenario="family:train", actor="entity", world_pool=8, batch_size=16,
                         buffer_size=500, hidden=16, steps=300, world_sampling="learnability")  # fmt: skip
    trainer = TRAINERS["maddpg"][1](config)
    state = jax.jit(trainer.init)(jax.random.PRNGKey(0))
    assert state.obs.shape[0] == 1 and state.world_index.shape == (1,)  # one environment, with its axis
    after, metrics = jax.jit(trainer.run, static_argnums=1)(state, 300)
    assert np.asarray(metrics["updated"]).any()
    assert all(np.isfinite(np.asarray(x)).all() for x in jax.tree.leaves((metrics, after.learner.actor)))
    assert after.world_success.shape == (8,)  # learnability sampling on the off-policy loop too
    assert np.any(np.asarray(after.world_success) != 0.5) == bool(np.asarray(metrics["train/done"]).any())
    from uavsearch.algorithms.common.team import masked_actions

    a = jnp.ones((3, 4, 2))
    np.testing.assert_array_equal(np.asarray(masked_actions(a, jnp.asarray(ACTIVE))), ACTIVE[..., None] * np.ones(2))
    assert masked_actions(a, None) is a
