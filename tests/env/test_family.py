"""The procedural family of worlds (env/worlds.py): valid draws, a held-out split, one program for all of it."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavsearch.env import worlds
from uavsearch.env.core import reset, step_env
from uavsearch.env.geometry import inside_rects, length2

FAMILY = worlds.Family()
BASE = FAMILY.env()


def test_the_split_is_disjoint_by_construction():
    test = set(np.asarray(worlds.test_seeds()).tolist())
    train = np.asarray(worlds.train_seeds(jax.random.PRNGKey(0), 100_000))
    assert len(test) == worlds.TEST_WORLDS and not test & set(train.tolist())
    assert np.all(train % 10 != 0) and len(set(train.tolist())) > 99_000  # and training sees many worlds
    # the test list is fixed: the same seeds for any key
    k = jax.random.PRNGKey(9)
    np.testing.assert_array_equal(worlds.split_seeds("test", k, 250), np.resize(worlds.test_seeds(), 250))


def test_every_draw_keeps_the_familys_promises_and_spans_its_ranges():
    seeds = jnp.concatenate([worlds.test_seeds(), worlds.train_seeds(jax.random.PRNGKey(1), 300)])
    envs = worlds.draw_many(seeds, FAMILY, BASE)
    assert bool(jnp.all(jax.vmap(lambda e: worlds.is_valid(e, FAMILY))(envs)))
    w = envs.world
    teams, counts = np.asarray(w.active.sum(1)), np.asarray(w.obstacle_valid.sum(1))
    assert set(teams.tolist()) == {2, 3, 4, 5, 6} and counts.min() <= 2 and counts.max() >= 22
    assert 0.3 < float(w.evasive.mean()) < 0.7
    sides = np.asarray(w.obstacles[..., 2:] - w.obstacles[..., :2])[np.asarray(w.obstacle_valid)]
    assert sides.min() >= 40.0 - 1e-3 and sides.max() <= 120.0 + 1e-3 and sides.min() < 45 and sides.max() > 115
    # starts in every corner (mirrored layouts)
    centres = np.asarray(jnp.sum(jnp.where(w.active[..., None], w.starts, 0.0), 1) / w.active.sum(1, keepdims=True))
    assert {(bool(x > 500), bool(y > 500)) for x, y in centres} == {(a, b) for a in (False, True) for b in (False, True)}


def test_a_world_is_its_seed():
    a, b, c = np.asarray(worlds.draw_many(jnp.array([30, 30, 31]), FAMILY, BASE).world.obstacles)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_episodes_in_drawn_worlds_start_clear_and_the_evader_spawns_unseen():
    envs = worlds.draw_many(worlds.test_seeds()[:40], FAMILY, BASE)
    keys = jax.random.split(jax.random.PRNGKey(2), 40)
    obs, s = jax.jit(jax.vmap(reset))(keys, envs)
    w = envs.world
    inside = jax.vmap(lambda p, r, v, a: jnp.any(inside_rects(p, r) & v[None] & a[:, None]))(s.pos, w.obstacles, w.obstacle_valid, w.active)
    seen = jnp.any(length2(s.target_pos[:, 0][:, None] - s.pos) <= 200.0**2 * w.active, -1)
    assert not bool(jnp.any(inside)) and not bool(jnp.any(seen))
    _, _, _, term, _, _ = jax.jit(jax.vmap(step_env))(keys, s, jnp.zeros((40, 6, 2)), envs)
    assert not bool(jnp.any(term))  # nobody fails on the first step


def test_family_names_are_scenarios_of_evaluate(tmp_path):
    from uavsearch.episodes import evaluate_policy

    m, meta = evaluate_policy("heuristic", "family:test", None, 30, 0, tmp_path / "f.json")
    assert m["episodes"] == 30 and 0.3 < m["success_rate"] < 1.0 and meta["programs"] == 1
    with pytest.raises(ValueError, match=r"split 'tset' is unknown; valid: family:train, family:test"):
        evaluate_policy("heuristic", "family:tset", None, 4, 0)
    with pytest.raises(ValueError, match="a family draws the evader of each world"):
        evaluate_policy("heuristic", "family:test", "random", 4, 0)
    from uavsearch.env.make import make

    with pytest.raises(ValueError, match="is a family of worlds"):
        make("family:train")


def test_render_records_an_episode_in_a_drawn_world():
    from uavsearch.episodes import record_policy

    ep = record_policy("heuristic", "family:test", None, seed=1)
    first = ep["states"][0]
    active = np.asarray(first.pos[:, 0]) > -1e3  # parked slots wait far outside
    assert 2 <= active.sum() <= 6 and np.all((np.asarray(first.pos)[active] >= 0) & (np.asarray(first.pos)[active] <= 1000))
    assert "family:test (a drawn world), seed 1" in ep["title"] and len(ep["states"]) >= 2
