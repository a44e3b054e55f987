"""What a command computes again on every call from the package's code alone, kept on disk between calls.

A repeated `uavsearch evaluate` spent most of its seconds redoing work whose result only the code, the
versions of its libraries and the CPU decide: tracing and lowering the rollout (the persistent compilation
cache keys its entries by the lowered program, so it cannot skip those), the eager start layout of a world
(`world.bind`: free cells and first radar returns, over a hundred small programs), the shapes of a trained
policy's weights (`registry.weights_shape`: tracing its trainer's init). `value` keeps such a result as a
pickle and `call` keeps a program's compiled executable, each under a key made of `fingerprint()` and what
the caller names (the program, the static arguments' repr, the dynamic arguments' shapes). A stored
executable is the one a compilation makes: its results are bitwise those of `jitted(*args)`.

Off unless a command turns it on (`enable`, which the `uavsearch` entry point calls with the persistent
cache): in a library user's process or a test a function may be patched after its program was stored.
It lives beside the persistent cache (`compiled.cache_dir()`/stored) and is off where that is
(`UAVSEARCH_JAX_CACHE=off`). A part whose repr names an object's address (`0x...`) is no key: nothing is
stored then. A file is written whole under a temporary name and renamed, so concurrent commands read a
whole entry or none; an entry that cannot be read is removed and made again. Beyond `MAX_BYTES` the least
recently used entries go.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import os
import pathlib
import pickle
import re
import types

from uavsearch.atomic import atomic_path

MAX_BYTES = 512 << 20
_ADDRESS = re.compile(r"0x[0-9a-fA-F]{6,}")
_on = False
_loaded: dict = {}  # path -> the executable read back (or kept) in this process


def enable() -> pathlib.Path | None:
    """Keep results in this process (and read those kept): the directory, or None where the cache is off."""
    global _on
    where = directory()
    _on = where is not None
    return where


def disable() -> None:
    """Stop keeping or reading results in this process (and let go of the executables read back)."""
    global _on
    _on = False
    _loaded.clear()


def directory() -> pathlib.Path | None:
    """Where results are kept: the persistent cache's directory/stored (None where the cache is off)."""
    from uavsearch.compiled import cache_dir

    where = cache_dir()
    return None if where is None else where / "stored"


@functools.lru_cache(maxsize=1)
def fingerprint() -> str:
    """A digest of everything a kept result depends on besides its own key: every source file of the
    package, the versions of the libraries that trace and compile, XLA's flags and the CPU's instruction sets."""
    from uavsearch.compiled import host_key
    from uavsearch.provenance import libraries

    h = hashlib.sha256(host_key().encode())
    h.update(f"XLA_FLAGS={os.environ.get('XLA_FLAGS', '')};".encode())  # they change the compiled code
    for name, version in libraries().items():
        h.update(f"{name}={version};".encode())
    root = pathlib.Path(__file__).resolve().parent
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


class _Unkeyable(Exception):
    """A part that names no value a later process could name alike (a closure, an object's address)."""


def describe(x) -> str:
    """A text naming a value as any process would: dataclasses and named tuples by their type and every
    field, functions by module and name (a closure or a lambda has none), other objects by their repr
    unless it holds an address. Raises _Unkeyable where there is no such text."""
    if x is None or isinstance(x, (str, bytes, bool, int, float, complex)):
        return repr(x)
    kind = f"{type(x).__module__}.{type(x).__qualname__}"
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return kind + "(" + ",".join(f"{f.name}={describe(getattr(x, f.name))}" for f in dataclasses.fields(x)) + ")"
    if isinstance(x, (tuple, list)):
        return kind + "(" + ",".join(map(describe, x)) + ")"
    if isinstance(x, dict):
        return kind + "{" + ",".join(f"{describe(k)}:{describe(v)}" for k, v in sorted(x.items(), key=repr)) + "}"
    if isinstance(x, functools.partial):
        return f"partial({describe(x.func)},{describe(x.args)},{describe(x.keywords)})"
    if isinstance(x, types.FunctionType):
        if x.__closure__ or "<" in x.__qualname__:
            raise _Unkeyable(x.__qualname__)
        return f"{x.__module__}.{x.__qualname__}"
    text = repr(x)
    if _ADDRESS.search(text):
        raise _Unkeyable(text)
    return kind + ":" + text


def _key(kind: str, parts) -> str | None:
    """The file name of an entry, None where a part has no stable description."""
    try:
        text = describe(parts)
    except _Unkeyable:
        return None
    return f"{kind}-{hashlib.sha256((fingerprint() + kind + text).encode()).hexdigest()[:32]}.pkl"


def _read(path: pathlib.Path):
    """An entry's object, or None where there is none or it cannot be read (then it is removed)."""
    try:
        data = path.read_bytes()
    except OSError:
        return None
    try:
        obj = pickle.loads(data)
        os.utime(path)  # recently used
        return obj
    except Exception:  # a damaged or foreign entry: make it again
        path.unlink(missing_ok=True)
        return None


def _write(path: pathlib.Path, obj) -> None:
    """Write an entry whole (temporary name, then rename) and trim the directory to MAX_BYTES."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp, tmp.open("wb") as f:
        pickle.dump(obj, f, protocol=pickle.HIGHEST_PROTOCOL)
    _trim(path.parent)


def _trim(where: pathlib.Path) -> None:
    """Remove the least recently used entries beyond MAX_BYTES."""
    entries = []
    for p in where.glob("*.pkl"):
        try:
            st = p.stat()
        except OSError:
            continue
        entries.append((st.st_mtime, st.st_size, p))
    total = sum(size for _, size, _ in entries)
    for _, size, p in sorted(entries, key=lambda e: e[0]):
        if total <= MAX_BYTES:
            break
        p.unlink(missing_ok=True)
        total -= size


def _path(kind: str, parts) -> pathlib.Path | None:
    """The entry's path, or None where nothing is kept (off, or no stable key)."""
    if not _on:
        return None
    name = _key(kind, parts)
    where = directory()
    return None if name is None or where is None else where / name


def value(kind: str, parts, make):
    """make(), kept under (kind, parts) once made: `parts` must name everything make() depends on besides
    the package's code; the result must pickle."""
    path = _path(kind, parts)
    if path is None:
        return make()
    kept = _read(path)
    if kept is not None:
        return kept[0]
    out = make()
    _write(path, (out,))
    return out


def call(jitted, args: tuple, static_argnums: tuple[int, ...] = ()):
    """jitted(*args) through its compiled executable, kept under the program's name, the static arguments'
    description and the others' shapes and types: a later call skips tracing, lowering and compiling.
    `jitted` is a `jax.jit` of a function with these static_argnums and no other jit option."""
    import jax

    path = None
    if _on:
        statics = tuple(args[i] for i in static_argnums)
        dynamic = tuple(a for i, a in enumerate(args) if i not in static_argnums)
        shapes = jax.tree.map(lambda x: (jax.numpy.shape(x), str(jax.numpy.result_type(x))), dynamic)
        name = getattr(jitted, "__wrapped__", jitted)
        path = _path("program", (name.__module__, name.__qualname__, statics, str(jax.tree.structure(dynamic)),
                                 jax.tree.leaves(shapes)))  # fmt: skip
    if path is None:
        return jitted(*args)
    from jax.experimental import serialize_executable

    if path in _loaded:  # read back already (a training's evaluations call it again and again)
        return _loaded[path](*dynamic)
    kept = _read(path)
    if kept is not None:
        try:
            _loaded[path] = serialize_executable.deserialize_and_load(*kept)
            return _loaded[path](*dynamic)
        except Exception:  # written by another jaxlib or machine despite the key: compile again
            _loaded.pop(path, None)
            path.unlink(missing_ok=True)
    compiled = _compile_afresh(jitted, args, static_argnums)
    out = compiled(*dynamic)
    try:
        kept = serialize_executable.serialize(compiled)
        again = serialize_executable.deserialize_and_load(*kept)(*dynamic)
        if _same(out, again):  # only an executable that reads back whole and computes the same is kept
            _write(path, kept)
            _loaded[path] = compiled
    except Exception:  # a program this jaxlib cannot serialize, or one that does not read back: unkept
        pass
    return out


def _compile_afresh(jitted, args, static_argnums):
    """jitted's executable for args compiled now, from neither the persistent cache nor this process's own:
    one the cache gave back does not serialize whole (XLA:CPU drops its kernels' symbols, and it fails when
    run after reading back). A new function that calls it traces anew (JAX keys its traces by the function),
    so no compiled program of this process matches it."""
    import jax
    from jax._src import compilation_cache  # private: the persistent cache's switch within this process

    fun = jitted.__wrapped__

    @functools.wraps(fun)
    def anew(*a):
        return fun(*a)

    lowered = jax.jit(anew, static_argnums=static_argnums).lower(*args)
    backend = jax.devices()[0].client
    if not (hasattr(compilation_cache, "_cache_used") and compilation_cache.is_cache_used(backend)):
        return lowered.compile()
    compilation_cache._cache_used = False
    try:
        return lowered.compile()
    finally:
        compilation_cache._cache_used = True


def _same(a, b) -> bool:
    """Whether two pytrees of arrays hold the same structure and bytes."""
    import jax
    import numpy as np

    if jax.tree.structure(a) != jax.tree.structure(b):
        return False
    return all(np.asarray(x).tobytes() == np.asarray(y).tobytes() for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)))
