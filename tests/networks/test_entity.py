"""The entity torso (`networks/entity.py`) and the entity actors of MAPPO, NGASAC and MADDPG: teammate order,
absent teammates, any team."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

import types

import pytest

from uavsearch.algorithms.common.team import for_scenario
from uavsearch.algorithms.registry import TRAINERS, check_team, make_config
from uavsearch.env import make
from uavsearch.env.core import reset
from uavsearch.env.observation import TARGET, TEAMMATE, ObsLayout, extras_layout
from uavsearch.networks.entity import EntityTorso, masked_softmax

R, TAIL = 16, TARGET.size + 3  # S0's radar rays; the target block and its three extras


def _obs(key, j: int, absent=()) -> jnp.ndarray:
    """A batch [4, O] of observations with j teammate blocks, the blocks in `absent` zero."""
    k_own, k_mates, k_tail = jax.random.split(key, 3)
    own = jax.random.uniform(k_own, (4, 5 + R), minval=-1.0, maxval=1.0)
    mates = jax.random.uniform(k_mates, (4, j, TEAMMATE.size), minval=-1.0, maxval=1.0)
    mates = mates.at[:, list(absent)].set(0.0) if absent else mates
    tail = jax.random.uniform(k_tail, (4, TAIL), minval=-1.0, maxval=1.0)
    return jnp.concatenate([own, mates.reshape(4, -1), tail], -1)


def _blocks(obs, j):
    """(own, [4, j, 7] teammate blocks, tail) of _obs's observations."""
    return obs[:, : 5 + R], obs[:, 5 + R : 5 + R + j * TEAMMATE.size].reshape(4, j, -1), obs[:, 5 + R + j * TEAMMATE.size :]


def _join(own, mates, tail):
    return jnp.concatenate([own, mates.reshape(mates.shape[0], -1), tail], -1)


TORSO = EntityTorso(radar_rays=R, tail=TAIL, hidden=32, heads=4)
PARAMS = jax.jit(TORSO.init)(jax.random.PRNGKey(0), _obs(jax.random.PRNGKey(1), 3))
APPLY = jax.jit(TORSO.apply)  # one program per teammate count (eagerly, every op would compile on its own)


def test_the_output_does_not_depend_on_the_teammates_order():
    obs = _obs(jax.random.PRNGKey(2), 5)
    own, mates, tail = _blocks(obs, 5)
    base = APPLY(PARAMS, obs)
    for perm in ([4, 3, 2, 1, 0], [1, 0, 2, 4, 3], [2, 4, 0, 3, 1]):
        np.testing.assert_allclose(APPLY(PARAMS, _join(own, mates[:, perm], tail)), base, rtol=1e-5, atol=1e-6)
    moved = _join(own, mates[:, [1, 0, 2, 3, 4]].at[:, 0].set(mates[:, 2]), tail)  # a teammate replaced: it reads it
    assert not np.allclose(APPLY(PARAMS, moved), base, atol=1e-4)


def test_an_absent_teammate_is_one_not_there_and_one_set_of_weights_reads_any_count():
    obs = _obs(jax.random.PRNGKey(3), 4, absent=(1, 3))
    own, mates, tail = _blocks(obs, 4)
    two = _join(own, mates[:, [0, 2]], tail)  # the same two teammates, no empty blocks
    np.testing.assert_allclose(APPLY(PARAMS, obs), APPLY(PARAMS, two), rtol=1e-5, atol=1e-6)
    for j in range(0, 6):
        out = APPLY(PARAMS, _obs(jax.random.PRNGKey(4), j))
        assert out.shape == (4, 32) and np.isfinite(np.asarray(out)).all()


def _direct(params, obs, j: int, heads: int = 4):
    """The torso computed the direct way, every teammate token projected to its key and value (numpy)."""
    p = jax.tree.map(np.asarray, params["params"])
    own, mates, tail = (np.asarray(x) for x in _blocks(obs, j))
    present = np.any(mates != 0.0, -1)

    def dense(name, x):
        return x @ p[name]["kernel"] + p[name]["bias"]

    def norm(name, x):
        mu, var = x.mean(-1, keepdims=True), x.var(-1, keepdims=True)
        return (x - mu) / np.sqrt(var + 1e-6) * p[name]["scale"] + p[name]["bias"]

    me = norm("own_norm", np.maximum(dense("own_embed", np.concatenate([own, tail], -1)), 0.0))
    them = norm("mate_norm", np.maximum(dense("mate_embed", mates), 0.0))
    w = me.shape[-1]
    d = w // heads
    q = dense("query", me).reshape(-1, heads, d)
    k, v = dense("key", them).reshape(-1, j, heads, d), dense("value", them).reshape(-1, j, heads, d)
    logits = np.einsum("bhd,bjhd->bhj", q, k) / np.sqrt(d)
    logits = np.where(present[:, None], logits, -np.inf)
    e = np.exp(logits - logits.max(-1, keepdims=True))
    a = e / e.sum(-1, keepdims=True)
    pooled = np.einsum("bhj,bjhd->bhd", a, v).reshape(-1, w)
    x = np.concatenate([me, pooled], -1)
    x = np.maximum(x @ p["MLP_0"]["Dense_0"]["kernel"] + p["MLP_0"]["Dense_0"]["bias"], 0.0)
    return np.maximum(x @ p["MLP_0"]["Dense_1"]["kernel"] + p["MLP_0"]["Dense_1"]["bias"], 0.0)


def test_the_torso_is_attention_over_every_teammates_projected_key_and_value():
    torso = EntityTorso(R, TAIL)
    obs = _obs(jax.random.PRNGKey(5), 3, absent=(1,))
    params = torso.init(jax.random.PRNGKey(6), obs)
    params = jax.tree.map(lambda x: x + 0.1 * jax.random.normal(jax.random.PRNGKey(7), x.shape), params)  # biases too
    np.testing.assert_allclose(np.asarray(jax.jit(torso.apply)(params, obs)), _direct(params, obs, 3), rtol=2e-4,
                               atol=2e-5)  # fmt: skip


def test_no_teammate_at_all_gives_finite_outputs_and_gradients():
    obs = _obs(jax.random.PRNGKey(5), 3, absent=(0, 1, 2))
    out = APPLY(PARAMS, obs)
    grads = jax.jit(jax.grad(lambda p: jnp.sum(TORSO.apply(p, obs) ** 2)))(PARAMS)
    assert np.isfinite(np.asarray(out)).all()
    assert all(np.isfinite(np.asarray(g)).all() for g in jax.tree.leaves(grads))
    own, _, tail = _blocks(obs, 3)
    np.testing.assert_allclose(out, APPLY(PARAMS, jnp.concatenate([own, tail], -1)), rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("algo,fields", [("mappo", dict(num_envs=2, rollout_steps=50)),
                                         ("ngasac", dict(batch_size=32, buffer_size=1000)),
                                         ("maddpg", dict(batch_size=32, buffer_size=1000))])  # fmt: skip
def test_an_entity_actor_flies_every_team_size_with_one_set_of_weights(algo, fields):
    config = make_config(algo, actor="entity", steps=1000, eval_every=1000, **fields)
    trainer = TRAINERS[algo][1](config)
    weights = trainer.weights(jax.jit(trainer.init)(jax.random.PRNGKey(0)))
    assert all(x.shape[0] != 3 or x.ndim == 1 for x in jax.tree.leaves(weights.actor))  # no per-searcher axis
    for n in (2, 4, 6):
        params = make("S0", "evasive").replace(starts=tuple((100.0 + 40.0 * i, 100.0) for i in range(n)),
                                               observed_teammates=n - 1)  # fmt: skip
        assert ObsLayout.of(params).size == 5 + 16 + 7 * (n - 1) + TARGET.size + extras_layout(params).size
        policy = trainer.policy.for_params(params)
        act = jax.jit(lambda w, k: policy(w).act(None, reset(k, params)[0], ())[0])
        actions = act(weights, jax.random.PRNGKey(n))
        assert actions.shape == (n, 2) and np.isfinite(np.asarray(actions)).all()


def test_an_entity_policy_observes_every_teammate_of_any_team_where_a_fixed_slot_one_cannot():
    s0 = make("S0", "evasive")
    two, five = (s0.replace(starts=tuple((100.0 + 40.0 * i, 100.0) for i in range(n))) for n in (2, 5))
    assert for_scenario(five, 3, any_team=True).observed_teammates == 4
    assert for_scenario(two, 3, any_team=True).observed_teammates == 1
    assert for_scenario(five, 3).observed_teammates == 2  # as trained: the three-searcher MLP's blocks
    trained = types.SimpleNamespace(env_params=s0, config=make_config("mappo", actor="entity"))
    check_team("e", trained, two)  # flies: it reads the one teammate there
    with pytest.raises(ValueError, match="needs at least 3"):
        check_team("m", types.SimpleNamespace(env_params=s0, config=make_config("mappo")), two)


def test_the_masked_softmax_by_hand_with_very_negative_logits():
    logits = jnp.array([[-200.0, -201.0, 5.0], [-200.0, -201.0, 5.0], [1.0, 2.0, 3.0]])
    present = jnp.array([[True, True, False], [False, False, False], [False, True, False]])
    got = np.asarray(masked_softmax(logits, present))
    e = np.exp([0.0, -1.0])
    np.testing.assert_allclose(got[0], [e[0] / e.sum(), e[1] / e.sum(), 0.0], rtol=1e-6)  # no underflow at -200
    np.testing.assert_array_equal(got[1], [0.0, 0.0, 0.0])  # nobody there
    np.testing.assert_array_equal(got[2], [0.0, 1.0, 0.0])
    grads = jax.grad(lambda x: jnp.sum(masked_softmax(x, present) * jnp.arange(3.0)))(logits)
    assert np.isfinite(np.asarray(grads)).all() and np.all(np.asarray(grads)[~np.asarray(present)] == 0.0)


def test_obstacle_tokens_are_keys_beside_the_teammates_in_any_order_and_an_absent_one_is_none():
    torso = EntityTorso(radar_rays=R, tail=TAIL, obstacles=3, hidden=32, heads=4)
    walls = jax.random.uniform(jax.random.PRNGKey(5), (4, 3, 7), minval=-1.0, maxval=1.0)
    obs = jnp.concatenate([_obs(jax.random.PRNGKey(4), 2), walls.reshape(4, -1)], -1)
    params = jax.jit(torso.init)(jax.random.PRNGKey(0), obs)
    assert {"obstacle_embed", "obstacle_norm"} <= set(params["params"])
    apply = jax.jit(torso.apply)
    out = apply(params, obs)
    shuffled = jnp.concatenate([obs[:, : -21], walls[:, [2, 0, 1]].reshape(4, -1)], -1)
    np.testing.assert_allclose(apply(params, shuffled), out, rtol=1e-5, atol=1e-6)
    moved = jnp.concatenate([obs[:, : -21], walls.at[:, 1].add(0.3).reshape(4, -1)], -1)
    assert np.abs(np.asarray(apply(params, moved) - out)).max() > 1e-4  # the obstacles are read
    gone = jnp.concatenate([obs[:, : -21], walls.at[:, 2].set(0.0).reshape(4, -1)], -1)
    two = EntityTorso(radar_rays=R, tail=TAIL, obstacles=2, hidden=32, heads=4)  # same parameters, one block fewer
    np.testing.assert_allclose(apply(params, gone), jax.jit(two.apply)(params, obs[:, : -7]), rtol=1e-5, atol=1e-6)


def test_obstacle_blocks_by_hand_nearest_first_and_zeros_past_the_worlds_obstacles():
    from uavsearch.env.observation import OBSTACLE

    params = make("S0", "evasive").replace(obstacles=((150.0, 80.0, 200.0, 120.0), (100.0, 300.0, 140.0, 400.0)),
                                           starts=((100.0, 100.0), (500.0, 500.0), (520.0, 520.0)), obs_obstacles=3)
    layout = ObsLayout.of(params)
    assert layout.size == ObsLayout.of(params.replace(obs_obstacles=0)).size + 3 * OBSTACLE.size
    obs, state = jax.jit(reset, static_argnums=1)(jax.random.PRNGKey(0), params)
    h = float(state.heading[0])
    near = np.asarray(layout.read(obs, "obstacle_0"))[0]
    # searcher 0 at (100, 100), heading h: the first rectangle's nearest point is (150, 100), 50 m east, bearing 0
    # (sin, cos of 0 - h); the second's is (100, 300), bearing pi / 2; half extents (25, 20) and (20, 50) m
    np.testing.assert_allclose(near, [0.05, 0.0, 0.05, -np.sin(h), np.cos(h), 0.025, 0.02], atol=1e-6)
    second = np.asarray(layout.read(obs, "obstacle_1"))[0]
    np.testing.assert_allclose(second, [0.0, 0.2, 0.2, np.cos(h), np.sin(h), 0.02, 0.05], atol=1e-6)  # 200 m north
    assert not np.asarray(layout.read(obs, "obstacle_2")).any()  # two obstacles: the third block is zeros
