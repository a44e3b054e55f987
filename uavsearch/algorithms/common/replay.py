"""Experience replay on Flashbax (uniform item buffer), and its compact form for checkpoints."""

from __future__ import annotations

from typing import NamedTuple

import flashbax as fbx
import jax
import jax.numpy as jnp
import numpy as np

from uavsearch.env.observation import GraphObs


class Transition(NamedTuple):
    """One team transition; obs and actions are [N, O] and [N, 2] (actions in [-1, 1])."""

    obs: jax.Array
    action: jax.Array
    reward: jax.Array  # []
    terminated: jax.Array  # [] bool: stops bootstrapping (truncation does not)
    next_obs: jax.Array  # the true next observation, also at an episode's end
    graph: GraphObs
    next_graph: GraphObs


def make_replay(capacity: int, batch_size: int):
    """A uniform replay of single transitions that can be sampled once it holds `batch_size` of them."""
    return fbx.make_item_buffer(max_length=capacity, min_length=batch_size, sample_batch_size=batch_size)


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
