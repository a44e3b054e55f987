"""The replay's own sample draws exactly the items Flashbax's sample draws, before and after it wraps."""

from __future__ import annotations

import flashbax as fbx
import jax
import jax.numpy as jnp
import numpy as np

from uavsearch.algorithms.common.replay import make_replay


def test_sample_equals_flashbax_while_filling_and_after_wrapping():
    ours = make_replay(50, 8)
    ref = fbx.make_item_buffer(max_length=50, min_length=8, sample_batch_size=8)
    state = ours.init({"x": jnp.zeros(3), "i": jnp.zeros((), jnp.int32)})
    checked = 0
    for i in range(130):
        state = ours.add(state, {"x": jnp.full(3, float(i)), "i": jnp.int32(i)})
        if i in (7, 20, 49, 50, 77, 129):  # first sampleable, partial, just full, wrapped, twice wrapped
            for k in range(4):
                got = ours.sample(state, jax.random.PRNGKey(k)).experience
                want = ref.sample(state, jax.random.PRNGKey(k)).experience
                np.testing.assert_array_equal(got["i"], want["i"])
                np.testing.assert_array_equal(got["x"], want["x"])
                assert set(np.asarray(got["i"]).tolist()) <= set(range(max(0, i - 49), i + 1))  # only stored items
                checked += 1
    assert checked == 24
