"""The critics over the team as a set (`critics.SetCritic`, the MLP critic on a family's worlds, and the MHGAT
critic with `pooled`, NGASAC's `--set-critic`): searcher order, absent searchers, and the trainers that use them."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from uavsearch.env.observation import GraphObs, self_layout
from uavsearch.networks.critics import GraphCritic, SetCritic

N, O = 4, 6
CRITIC = SetCritic(hidden=16)
OBS = jax.random.normal(jax.random.PRNGKey(0), (3, N, O))
ACT = jax.random.uniform(jax.random.PRNGKey(1), (3, N, 2), minval=-1.0, maxval=1.0)
PRESENT = jnp.array([[True, True, True, True], [True, False, True, False], [False, True, True, True]])
PARAMS = jax.jit(CRITIC.init)(jax.random.PRNGKey(2), OBS.reshape(3, -1), ACT.reshape(3, -1), PRESENT)
APPLY = jax.jit(CRITIC.apply)


def _q(obs, act, present):
    return APPLY(PARAMS, obs.reshape(3, -1), act.reshape(3, -1), present)


def test_the_set_critic_reads_the_team_in_any_order():
    order = jnp.array([2, 0, 3, 1])
    np.testing.assert_allclose(_q(OBS[:, order], ACT[:, order], PRESENT[:, order]), _q(OBS, ACT, PRESENT), rtol=1e-5)


def test_an_absent_searcher_counts_for_nothing_and_a_present_one_does():
    q = _q(OBS, ACT, PRESENT)
    changed = _q(OBS.at[1, 1].add(5.0), ACT.at[1, 1].set(0.3), PRESENT)  # searcher 1 is absent in row 1
    np.testing.assert_allclose(changed[1], q[1], rtol=1e-6)
    moved = _q(OBS, ACT.at[0, 1].set(-ACT[0, 1]), PRESENT)  # searcher 1 is present in row 0
    assert abs(float(moved[0] - q[0])) > 1e-5


def test_on_a_family_masac_and_maddpg_train_with_the_set_critic_and_on_one_world_with_the_mlp_one():
    from uavsearch.algorithms.maddpg.train import make_trainer as maddpg_trainer
    from uavsearch.algorithms.registry import make_config
    from uavsearch.algorithms.sac.networks import make_networks
    from uavsearch.networks.critics import MLPCritic

    family = make_config("masac", scenario="family:train", actor="entity", world_pool=4)
    nets = make_networks(family, family.make_env_params())
    assert isinstance(nets.critic.critic, SetCritic) and nets.pooled
    one = make_config("masac")
    assert isinstance(make_networks(one, one.make_env_params()).critic.critic, MLPCritic)
    ngasac = make_config("ngasac", scenario="family:train", actor="entity", world_pool=4)
    assert not make_networks(ngasac, ngasac.make_env_params()).pooled  # its MHGAT critic masks by itself
    trainer = maddpg_trainer(make_config("maddpg", scenario="family:train", actor="entity", world_pool=4, steps=64,
                                         batch_size=16, buffer_size=64, eval_every=64, hidden=16))
    state = jax.jit(trainer.init)(jax.random.PRNGKey(0))
    assert "MLP_1" in state.learner.critic["params"]  # the pooled head after the per-searcher layers
    state, metrics = jax.jit(trainer.run, static_argnums=1)(state, 64)
    assert np.isfinite(np.asarray(metrics["losses/q"])).all()


# the MHGAT critic's inputs for the same teams: self blocks of F features (zeros where a searcher is absent), K
# obstacles per searcher and a target known in rows 0 and 2
F, K = self_layout(3).size, 3
GRAPH = GraphObs(searchers=jnp.where(PRESENT[..., None], jax.random.normal(jax.random.PRNGKey(3), (3, N, F)), 0.0),
                 obstacles=jax.random.normal(jax.random.PRNGKey(4), (3, N, K, 2)),
                 obstacle_mask=jax.random.uniform(jax.random.PRNGKey(5), (3, N, K)) < 0.7,
                 target=jax.random.normal(jax.random.PRNGKey(6), (3, F)), target_mask=jnp.array([True, False, True]))
POOLED = GraphCritic(hidden=16, gat_features=4, masked=True, pooled=True)
POOLED_PARAMS = jax.jit(POOLED.init)(jax.random.PRNGKey(7), OBS.reshape(3, -1), ACT.reshape(3, -1), GRAPH)
POOLED_APPLY = jax.jit(POOLED.apply)


def _pooled_q(obs, act, graph):
    return POOLED_APPLY(POOLED_PARAMS, obs.reshape(3, -1), act.reshape(3, -1), graph)


def _searchers_in(order, obs, act, graph):
    """The same teams with their searchers listed in `order` (the target is no searcher's)."""
    return (obs[:, order], act[:, order], graph._replace(searchers=graph.searchers[:, order],
            obstacles=graph.obstacles[:, order], obstacle_mask=graph.obstacle_mask[:, order]))  # fmt: skip


def test_the_pooled_mhgat_critic_reads_the_team_in_any_order():
    q = _pooled_q(OBS, ACT, GRAPH)
    np.testing.assert_allclose(_pooled_q(*_searchers_in(jnp.array([2, 0, 3, 1]), OBS, ACT, GRAPH)), q, rtol=1e-5, atol=1e-6)
    # the joint (paper's) form reads the searchers slot by slot: the same reordering moves its value
    joint = GraphCritic(hidden=16, gat_features=4, masked=True)
    p = joint.init(jax.random.PRNGKey(7), OBS.reshape(3, -1), ACT.reshape(3, -1), GRAPH)
    reordered = _searchers_in(jnp.array([2, 0, 3, 1]), OBS, ACT, GRAPH)
    moved = joint.apply(p, reordered[0].reshape(3, -1), reordered[1].reshape(3, -1), reordered[2])
    assert float(jnp.max(jnp.abs(moved - joint.apply(p, OBS.reshape(3, -1), ACT.reshape(3, -1), GRAPH)))) > 1e-5


def test_in_the_pooled_mhgat_critic_an_absent_searcher_counts_for_nothing_and_a_present_one_does():
    q = _pooled_q(OBS, ACT, GRAPH)
    # searcher 1 is absent in row 1: its observation, action and obstacles change nothing
    ghost = GRAPH._replace(obstacles=GRAPH.obstacles.at[1, 1].add(3.0))
    np.testing.assert_allclose(_pooled_q(OBS.at[1, 1].add(5.0), ACT.at[1, 1].set(0.3), ghost)[1], q[1], rtol=1e-6)
    moved = _pooled_q(OBS, ACT.at[0, 1].set(-ACT[0, 1]), GRAPH)  # searcher 1 is present in row 0
    assert abs(float(moved[0] - q[0])) > 1e-5


def test_ngasac_with_set_critic_trains_on_a_family_with_the_pooled_mhgat_critic():
    from uavsearch.algorithms.registry import make_config
    from uavsearch.algorithms.sac.networks import make_networks
    from uavsearch.algorithms.sac.train import make_trainer

    config = make_config("ngasac", scenario="family:train", actor="entity", world_pool=4, set_critic=True, steps=64,
                         batch_size=16, buffer_size=64, eval_every=64, hidden=16, gat_features=4)  # fmt: skip
    nets = make_networks(config, config.make_env_params())
    assert nets.critic.critic.pooled and nets.critic.critic.masked and not nets.pooled  # it reads the graph
    trainer = make_trainer(config)
    state = jax.jit(trainer.init)(jax.random.PRNGKey(0))
    state, metrics = jax.jit(trainer.run, static_argnums=1)(state, 64)
    assert np.isfinite(np.asarray(metrics["losses/q"])).all() and np.isfinite(np.asarray(metrics["losses/actor"])).all()
