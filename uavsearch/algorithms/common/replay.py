"""Experience replay on Flashbax (uniform item buffer), and its compact form for checkpoints."""

from __future__ import annotations

from typing import NamedTuple

import flashbax as fbx
import jax
import jax.numpy as jnp
import numpy as np
from flashbax.buffers.trajectory_buffer import TrajectoryBufferSample

from uavsearch import rng
from uavsearch.env.observation import GraphObs


class Transition(NamedTuple):
    """One team transition; obs and actions are [N, O] and [N, 2] (actions in [-1, 1])."""

    obs: jax.Array
    action: jax.Array
    reward: jax.Array  # []
    terminated: jax.Array  # [] bool: stops bootstrapping (truncation does not)
    next_obs: jax.Array  # the true next observation, also at an episode's end
    graph: GraphObs | None  # None for learners that do not read the graph inputs
    next_graph: GraphObs | None
    # filled in a sampled batch only (`offpolicy.make_offpolicy`), never stored:
    actor_obs: jax.Array | None = None  # obs as the actors read them
    actor_next_obs: jax.Array | None = None
    active: jax.Array | None = None  # [N] bool on a family: the searchers of the transition's world


def make_replay(capacity: int, batch_size: int, add_batches: bool = False):
    """A uniform replay of single transitions that can be sampled once it holds `batch_size` of them;
    with `add_batches`, `add` takes transitions stacked on a leading axis (stored in that order).

    Flashbax's item buffer, with its `sample` replaced by `sample_items`: the same batch for the
    same key, drawn without jax.random's rolled loops; and its write index strongly typed.
    """
    buffer = fbx.make_item_buffer(max_length=capacity, min_length=batch_size, sample_batch_size=batch_size,
                                  add_batches=add_batches)  # fmt: skip

    def init(example):
        """An empty buffer for items shaped like `example`."""
        # Flashbax's write index starts weak-typed; a checkpoint gives it back strong, and the resumed
        # run loop would compile again: keep it strong from the start (the same int32 values)
        state = buffer.init(example)
        return state.replace(current_index=jnp.asarray(state.current_index, jnp.int32))

    def sample(state, key):
        """A batch of items, as Flashbax's sample returns it."""
        return TrajectoryBufferSample(experience=sample_items(state, key, batch_size))

    return buffer.replace(init=init, sample=sample)


def sample_items(state, key: jax.Array, batch_size: int):
    """`batch_size` items drawn uniformly from the filled part of an item-buffer state: exactly the
    items Flashbax's own sample draws for the same key (tested), with the indices from `rng.randint`.

    Flashbax draws them with jax.random.randint, which on the CPU runs four rolled Threefry loops
    per update (one pair draws the row of a buffer that has a single row, so it is always 0).
    """
    capacity = jax.tree.leaves(state.experience)[0].shape[1]
    stored = jnp.where(state.is_full, capacity, state.current_index)
    oldest = jnp.where(state.is_full, state.current_index, 0)  # the logical start once it wraps
    _, k_items = rng.split(key)
    index = (oldest + rng.randint(k_items, (batch_size,), 0, stored)) % capacity
    return jax.tree.map(lambda x: x[0, index], state.experience)


def filled(state) -> int:
    """How many items a buffer state holds."""
    capacity = int(jax.tree.leaves(state.experience)[0].shape[1])
    return capacity if bool(state.is_full) else int(state.current_index)


def compact(state) -> dict[str, np.ndarray]:
    """Numpy leaves of a buffer state with only the filled rows kept (saves disk on checkpoints)."""
    n = filled(state)
    leaves = jax.tree.leaves(state.experience)
    out = {f"experience_{i}": np.asarray(x[:, :n]) for i, x in enumerate(leaves)}
    out["current_index"], out["is_full"] = np.asarray(state.current_index), np.asarray(state.is_full)
    return out


def expand(arrays: dict[str, np.ndarray], template):
    """Inverse of `compact`, with the rows past the filled part zero as in a fresh buffer."""
    leaves, treedef = jax.tree.flatten(template.experience)
    full = []
    for i, x in enumerate(leaves):
        saved = arrays[f"experience_{i}"]
        buf = np.zeros(x.shape, x.dtype)
        buf[:, : saved.shape[1]] = saved
        full.append(jnp.asarray(buf))
    return template.replace(experience=jax.tree.unflatten(treedef, full),
                            current_index=jnp.asarray(arrays["current_index"]),
                            is_full=jnp.asarray(arrays["is_full"]))  # fmt: skip
