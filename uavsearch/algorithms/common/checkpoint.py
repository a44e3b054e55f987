"""Pytree checkpoints as .npz files of numbered leaves, written atomically, restored onto a template.

The template (from the trainer's `init`, or `jax.eval_shape` of it) carries the tree structure,
so a checkpoint holds only arrays; a mismatch in leaf count or shape is a clear error.
"""

from __future__ import annotations

import json
import os
import pathlib

import jax
import jax.numpy as jnp
import numpy as np


def save(path: pathlib.Path, tree, extra: dict[str, np.ndarray] | None = None, meta: dict | None = None) -> None:
    """Write tree's leaves (and `extra` arrays) to path/state.npz and `meta` to path/meta.json, atomically."""
    path.mkdir(parents=True, exist_ok=True)
    arrays = {f"leaf_{i}": np.asarray(x) for i, x in enumerate(jax.tree.leaves(tree))}
    arrays.update({f"extra_{k}": v for k, v in (extra or {}).items()})
    tmp = path / "state.tmp.npz"
    with open(tmp, "wb") as f:
        np.savez(f, **arrays)
    os.replace(tmp, path / "state.npz")
    (path / "meta.tmp.json").write_text(json.dumps(meta or {}, indent=2) + "\n")
    os.replace(path / "meta.tmp.json", path / "meta.json")


def load(path: pathlib.Path, template) -> tuple[object, dict[str, np.ndarray], dict]:
    """(tree shaped like template, extra arrays, meta) from a directory written by `save`."""
    with np.load(path / "state.npz") as z:
        arrays = {k: z[k] for k in z.files}
    leaves, treedef = jax.tree.flatten(template)
    n_saved = sum(k.startswith("leaf_") for k in arrays)
    if n_saved != len(leaves):
        raise ValueError(f"checkpoint {path} holds {n_saved} arrays, the config expects {len(leaves)}")
    restored = []
    for i, t in enumerate(leaves):
        x = arrays[f"leaf_{i}"]
        if x.shape != t.shape:
            raise ValueError(f"checkpoint {path}: array {i} has shape {x.shape}, the config expects {t.shape}")
        restored.append(jnp.asarray(x, dtype=t.dtype))
    extra = {k[len("extra_"):]: v for k, v in arrays.items() if k.startswith("extra_")}
    meta = json.loads((path / "meta.json").read_text()) if (path / "meta.json").exists() else {}
    return jax.tree.unflatten(treedef, restored), extra, meta


def without_replay(state):
    """A training state as checkpoints/last holds its tree: the replay (if any) is saved apart, compacted."""
    return state._replace(replay=None) if hasattr(state, "replay") else state
