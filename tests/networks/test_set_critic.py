"""The MLP critic over the team as a set (`critics.SetCritic`, on a family's worlds): searcher order, absent
searchers, and the family trainers that use it."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from uavsearch.networks.critics import SetCritic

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
