"""MAPPO's recurrent actor (memory gru): the carry resets exactly at episode starts, the training sequences replay
the collection's densities exactly, a checkpoint flies any team with a carry per searcher, and what it refuses."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavsearch.algorithms.registry import TRAINERS, make_config
from uavsearch.env.core import reset
from uavsearch.env.make import make
from uavsearch.networks.recurrent import Memory, RecurrentActor

# two iterations of 70 steps end on S0's 140-step horizon: every environment then starts an episode, by
# truncation or after an earlier end; chunks of 35 steps start mid-episode, so the replay needs the stored carry
TINY = dict(algo="mappo", memory="gru", actor="entity", hidden=16, num_envs=4, rollout_steps=70, seq_len=35,
            minibatches=2, epochs=2, steps=280, eval_every=280, eval_episodes=2)  # fmt: skip


def test_a_start_zeroes_the_incoming_carry_and_an_end_makes_the_next_step_a_start():
    module = RecurrentActor(hidden=8)
    obs = jax.random.normal(jax.random.PRNGKey(0), (3, 5))
    fresh = Memory.fresh((3,), 8)
    params = module.init(jax.random.PRNGKey(1), obs, fresh)
    apply = jax.jit(module.apply)
    stale = fresh._replace(h=jax.random.normal(jax.random.PRNGKey(2), (3, 8)))
    h0, d0 = apply(params, obs, fresh)
    h1, d1 = apply(params, obs, stale)  # a start: the stale carry is not read
    np.testing.assert_array_equal(h0, h1)
    np.testing.assert_array_equal(d0.mean, d1.mean)
    h2, d2 = apply(params, obs, stale._replace(start=jnp.zeros(3, bool)))  # mid-episode: it is
    assert np.abs(np.asarray(h2 - h0)).min() > 0 and np.abs(np.asarray(d2.mean - d0.mean)).max() > 1e-4
    action = jnp.full((3, 2), 0.5)
    after = fresh.after(h2, action, jnp.array([True, False, True]))
    np.testing.assert_array_equal(after.start, [True, False, True])
    np.testing.assert_array_equal(after.prev_action, [[0.0, 0.0], [0.5, 0.5], [0.0, 0.0]])
    np.testing.assert_array_equal(after.h, h2)  # kept: the next step zeroes it where it starts


def test_a_stored_sequence_replays_exactly_the_steps_one_by_one():
    """sequence=True (torso and heads on all steps at once, the cell scanned) against a Python loop of single steps
    from the same first carry, with starts inside the sequence."""
    module = RecurrentActor(hidden=8)
    length, batch = 6, 3
    obs = jax.random.normal(jax.random.PRNGKey(0), (length, batch, 5))
    prev = jax.random.uniform(jax.random.PRNGKey(1), (length, batch, 2), minval=-1, maxval=1)
    start = jnp.zeros((length, batch), bool).at[0, 0].set(True).at[3, 1].set(True).at[4, 2].set(True)
    h0 = jax.random.normal(jax.random.PRNGKey(2), (length, batch, 8))  # only step 0's is read
    params = module.init(jax.random.PRNGKey(3), obs[0], Memory(h0[0], prev[0], start[0]))
    hs, dist = jax.jit(lambda p, o, m: module.apply(p, o, m, sequence=True))(params, obs, Memory(h0, prev, start))
    step = jax.jit(module.apply)
    h, means, carries = h0[0], [], []
    for t in range(length):
        h, d = step(params, obs[t], Memory(h, prev[t], start[t]))
        carries.append(h)
        means.append(d.mean)
    np.testing.assert_allclose(hs, np.stack(carries), atol=1e-6)
    np.testing.assert_allclose(dist.mean, np.stack(means), atol=1e-6)
    assert np.abs(np.asarray(hs[1:] - h0[1:])).min() > 0  # the later carries were recomputed, not read


def test_training_replays_the_collected_densities_and_every_episode_starts_with_a_fresh_memory():
    config = make_config(**{**TINY, "actor_warmup": 10_000})  # the actor is not updated: the replay must match
    trainer = TRAINERS["mappo"][1](config)
    state = jax.jit(trainer.init)(jax.random.PRNGKey(3))
    assert bool(state.memory.start.all()) and not np.asarray(state.memory.h).any()
    run = jax.jit(trainer.run, static_argnums=1)
    changes, ended_early, reset_at_boundary = [], 0, 0
    for _ in range(4):
        state, metrics = run(state, 280)  # one iteration: 70 steps of the 4 environments
        starts = np.asarray(state.env.t) == 0  # an environment just reset (auto-reset) is at its step 0
        np.testing.assert_array_equal(np.asarray(state.memory.start), np.repeat(starts[:, None], 3, 1))
        assert not np.asarray(state.memory.prev_action)[starts].any()
        assert np.asarray(state.memory.prev_action)[~starts].any()
        reset_at_boundary += int(starts.sum())
        changes.append(np.asarray(metrics["losses/logp_change"]))
        done, length = np.asarray(metrics["train/done"]), np.asarray(metrics["train/length"])
        ended_early += int((done & (length < 140)).sum())  # episodes that ended (and reset) within the rollouts
    assert reset_at_boundary  # some environment was truncated at 140 steps and auto-reset as an iteration ended
    assert ended_early > 4  # terminations mid-sequence happened, and their resets were replayed too
    assert max(float(c.max()) for c in changes) < 1e-4  # |replayed logp - collected logp|, from the stored carries


def test_a_recurrent_entity_checkpoint_flies_any_team_with_a_carry_per_searcher():
    trainer = TRAINERS["mappo"][1](make_config(**TINY))
    weights = trainer.weights(jax.jit(trainer.init)(jax.random.PRNGKey(0)))
    for n in (2, 6):
        params = make("S0", "evasive").replace(starts=tuple((100.0 + 40.0 * i, 100.0) for i in range(n)),
                                               observed_teammates=n - 1)  # fmt: skip
        policy = trainer.policy.for_params(params)

        def two_steps(w, key):
            acting, obs = policy(w), reset(key, params)[0]
            memory = acting.init(key)
            first, memory = acting.act(None, obs, memory)
            second, memory2 = acting.act(None, obs, memory)
            return first, second, memory, memory2

        first, second, memory, memory2 = jax.jit(two_steps)(weights, jax.random.PRNGKey(n))
        assert memory.h.shape == (n, 16) and not np.asarray(memory.start).any()
        assert np.isfinite(np.asarray(second)).all() and first.shape == (n, 2)
        assert np.abs(np.asarray(memory2.h - memory.h)).max() > 0  # the carry moves on: it is read


@pytest.mark.parametrize("fields,message", [
    (dict(seq_len=30), "seq_len=30 must divide rollout_steps=70"),
    (dict(minibatches=3), "minibatches=3 must divide the 8 sequences"),
    (dict(imitation="dagger"), "imitation='dagger' imitates step by step: it needs memory none"),
    (dict(memory="lstm"), "memory='lstm' is unknown; valid: none, gru"),
])  # fmt: skip
def test_what_a_recurrent_config_refuses_is_named(fields, message):
    with pytest.raises(ValueError, match=message):
        make_config(**{**TINY, **fields})
