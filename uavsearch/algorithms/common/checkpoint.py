"""Pytree checkpoints as .npz files of numbered leaves with a meta.json, written atomically as a set, restored onto a template.

The template (from the trainer's `init`, or `jax.eval_shape` of it) carries the tree structure,
so a checkpoint holds only arrays; a mismatch in leaf count or shape is a clear error.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import zipfile
import zlib

import jax
import jax.numpy as jnp
import numpy as np


class DamagedCheckpoint(ValueError):
    """A checkpoint's files cannot be read back (cut short, overwritten, or missing a part)."""


def _aside(path: pathlib.Path, what: str) -> pathlib.Path:
    """The hidden sibling where a set is written (`partial`) or the one it replaces waits (`old`); hidden, so
    that no glob of checkpoint names (top/step_*) sees them."""
    return path.parent / f".{path.name}.{what}"


def recover(path: pathlib.Path) -> None:
    """Finish a swap that `save` was stopped in: the replaced set goes back where it was if no new one came."""
    old = _aside(path, "old")
    if not old.is_dir():
        return
    if (path / "state.npz").exists():  # stopped after the new set took its place
        shutil.rmtree(old)
        return
    if path.is_dir():
        shutil.rmtree(path)
    os.replace(old, path)


def present(path: pathlib.Path) -> bool:
    """Whether a checkpoint set was written at path (whole or damaged), counting one a stopped swap left aside."""
    return (path / "state.npz").exists() or (_aside(path, "old") / "state.npz").exists()


def save(path: pathlib.Path, tree, extra: dict[str, np.ndarray] | None = None, meta: dict | None = None) -> None:
    """Write tree's leaves (and `extra` arrays) to path/state.npz and `meta` to path/meta.json, atomically as a set.

    Both files are written and flushed into a hidden sibling directory, which then takes path's place, so a
    reader finds either the old pair or the new one, never one of each; a write stopped part-way leaves the
    old set (see `recover`).
    """
    recover(path)
    partial, old = _aside(path, "partial"), _aside(path, "old")
    if partial.exists():
        shutil.rmtree(partial)
    partial.mkdir(parents=True)
    arrays = {f"leaf_{i}": np.asarray(x) for i, x in enumerate(jax.tree.leaves(tree))}
    arrays.update({f"extra_{k}": v for k, v in (extra or {}).items()})
    with open(partial / "state.npz", "wb") as f:
        np.savez(f, **arrays)
        f.flush()
        os.fsync(f.fileno())
    with open(partial / "meta.json", "w") as f:
        f.write(json.dumps(meta or {}, indent=2) + "\n")
        f.flush()
        os.fsync(f.fileno())
    if path.exists():
        os.replace(path, old)
    os.replace(partial, path)
    if old.exists():
        shutil.rmtree(old)


def _read(path: pathlib.Path) -> tuple[dict[str, np.ndarray], dict]:
    """(arrays, meta) of a checkpoint directory, or DamagedCheckpoint naming the file that cannot be read."""
    recover(path)
    state = path / "state.npz"
    try:
        with np.load(state) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, EOFError, ValueError, zipfile.BadZipFile, zlib.error) as e:
        raise DamagedCheckpoint(f"checkpoint file {str(state)!r} is damaged ({type(e).__name__}: {e}); "
                                f"nothing was changed") from None  # fmt: skip
    meta_path = path / "meta.json"
    try:
        meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    except (OSError, ValueError) as e:
        raise DamagedCheckpoint(f"checkpoint file {str(meta_path)!r} is damaged ({type(e).__name__}: {e}); "
                                f"nothing was changed") from None  # fmt: skip
    return arrays, meta


def load(path: pathlib.Path, template) -> tuple[object, dict[str, np.ndarray], dict]:
    """(tree shaped like template, extra arrays, meta) from a directory written by `save`."""
    arrays, meta = _read(path)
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
    return jax.tree.unflatten(treedef, restored), extra, meta


def intact(run_dir: pathlib.Path) -> dict[str, int | None]:
    """name -> step of every checkpoint of a run that reads back whole: last, best, start, step_N (newest first)."""
    from uavsearch.algorithms.common.rundir import RunDir

    run = RunDir(pathlib.Path(run_dir))
    out = {}
    for d in [run.last, run.best, run.start, *reversed(run.tops())]:
        if not present(d):
            continue
        try:
            out[d.name] = _read(d)[1].get("step")
        except DamagedCheckpoint:
            continue
    return out


def intact_note(run_dir: pathlib.Path, purpose: str) -> str:
    """A sentence naming the run's intact checkpoints and how to use one (`purpose`: 'evaluate' or 'train')."""
    found = intact(run_dir)
    if not found:
        return f"no other checkpoint of {str(run_dir)!r} is intact"
    listed = ", ".join(f"{n} (step {s})" for n, s in found.items())
    if purpose == "evaluate":
        return f"intact in {str(run_dir)!r}: {listed}; evaluate one as {run_dir}:{next(iter(found))}"
    offers = [n for n in found if n == "best"] + [n for n in found if n.startswith("step_")][:1]
    if not offers:
        return f"intact in {str(run_dir)!r}: {listed}"
    return (f"intact in {str(run_dir)!r}: {listed}; to go on, rerun with " + " or ".join(f"--from {n}" for n in offers) +
            ": training restarts at that checkpoint's step from its actors, critics, optimisers and replay begun anew")


def saved_tree(state):
    """A training state as checkpoints/last holds its tree: without the replay (if any), saved apart and
    compacted, and without the world, the trainer's own, which a load puts back (`runner.load_state`)."""
    return state._replace(**{k: None for k in ("replay", "world") if hasattr(state, k)})
