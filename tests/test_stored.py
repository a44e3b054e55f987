"""Results kept between commands (`uavsearch.stored`): a kept executable runs bitwise as compiled, untraced."""

from __future__ import annotations

import functools
import json
import os
import pathlib
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavsearch import compiled, stored

ROOT = pathlib.Path(__file__).resolve().parents[1]  # where `tests` imports from in a subprocess


@pytest.fixture
def kept(monkeypatch, tmp_path):
    """Keeping on, in a directory of this test's own."""
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path / "cache"))
    assert stored.enable() == tmp_path / "cache" / "stored"
    yield tmp_path / "cache" / "stored"
    stored.disable()


traced = []


@functools.partial(jax.jit, static_argnums=(1,))
def _chain(x, times):
    """A small program with a static argument; counts its tracings."""
    traced.append(times)
    for _ in range(times):
        x = jnp.cumsum(jnp.sin(x) * 1.5) / (1.0 + jnp.cos(x) ** 2)
    return {"y": x, "s": x @ x}


def test_a_kept_program_runs_untraced_and_bitwise(kept):
    x = jnp.linspace(0.0, 1.0, 64)
    expected = jax.tree.map(np.asarray, _chain(x, 3))
    jax.clear_caches()  # so that tracing counts
    traced.clear()
    first = stored.call(_chain, (x, 3), static_argnums=(1,))
    assert traced == [3] and len(list(kept.glob("program-*.pkl"))) == 1
    second = stored.call(_chain, (x, 3), static_argnums=(1,))
    assert traced == [3]  # read back: not traced again
    for got in (first, second):
        assert jax.tree.structure(got) == jax.tree.structure(expected)
        jax.tree.map(np.testing.assert_array_equal, jax.tree.map(np.asarray, got), expected)
    stored.call(_chain, (x, 4), static_argnums=(1,))  # another static value: another program
    stored.call(_chain, (x[:32], 3), static_argnums=(1,))  # another shape: another program
    assert traced == [3, 4, 3] and len(list(kept.glob("program-*.pkl"))) == 3


def test_off_keeps_nothing_and_computes_the_same(monkeypatch, tmp_path):
    x = jnp.linspace(0.0, 1.0, 64)
    monkeypatch.setenv(compiled.CACHE_ENV, "off")
    assert stored.enable() is None
    made = []
    assert stored.value("thing", (1,), lambda: made.append(1) or 7) == 7
    assert stored.value("thing", (1,), lambda: made.append(1) or 7) == 7
    assert made == [1, 1]
    got = stored.call(_chain, (x, 2), static_argnums=(1,))
    np.testing.assert_array_equal(np.asarray(got["s"]), np.asarray(_chain(x, 2)["s"]))
    stored.disable()
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path))
    assert stored.value("thing", (1,), lambda: 8) == 8  # enabled, not on: nothing read or kept
    assert not (tmp_path / "stored").exists()


def test_a_value_is_made_once_per_key_and_a_damaged_entry_again(kept):
    made = []

    def make(v):
        made.append(v)
        return {"v": np.arange(v)}

    assert stored.value("thing", ("a", 3), lambda: make(3))["v"].tolist() == [0, 1, 2]
    assert stored.value("thing", ("a", 3), lambda: make(3))["v"].tolist() == [0, 1, 2]
    assert stored.value("thing", ("a", 4), lambda: make(4))["v"].tolist() == [0, 1, 2, 3]
    assert made == [3, 4]
    for entry in kept.glob("thing-*.pkl"):
        entry.write_bytes(b"cut sho")
    assert stored.value("thing", ("a", 3), lambda: make(3))["v"].tolist() == [0, 1, 2]
    assert made == [3, 4, 3]


def test_a_closure_or_an_address_is_no_key_so_nothing_is_kept(kept):
    scale = 2.0
    made = []
    assert stored.value("thing", (lambda v: v * scale,), lambda: made.append(1) or 1) == 1
    assert stored.value("thing", (object(),), lambda: made.append(1) or 1) == 1
    assert stored.value("thing", (lambda v: v * scale,), lambda: made.append(1) or 1) == 1
    assert made == [1, 1, 1] and not kept.exists()


def test_describe_names_values_by_their_content():
    from uavsearch.algorithms.registry import make_config
    from uavsearch.env.make import make

    assert stored.describe(make("S0", "evasive")) == stored.describe(make("S0", "evasive"))
    assert stored.describe(make("S0", "evasive")) != stored.describe(make("S0", "random"))
    assert stored.describe(make_config("ngasac")) != stored.describe(make_config("ngasac", hidden=32))
    assert stored.describe(compiled.map_limit) == "uavsearch.compiled.map_limit"
    assert stored.describe(functools.partial(compiled.release_if_crowded, share=0.1)) != stored.describe(
        functools.partial(compiled.release_if_crowded, share=0.2))
    with pytest.raises(stored._Unkeyable):
        stored.describe(lambda: 0)


def test_the_least_recently_used_entries_go_beyond_the_limit(kept, monkeypatch):
    monkeypatch.setattr(stored, "MAX_BYTES", 3000)
    for i in range(4):
        stored.value("big", (i,), lambda: np.zeros(1000, np.uint8))
        entry = next(p for p in kept.glob("big-*.pkl") if p.name == stored._key("big", (i,)))
        os.utime(entry, (1000.0 + i, 1000.0 + i))  # the order of use, whatever the clock's grain
    left = sorted(p.name for p in kept.glob("big-*.pkl"))
    assert left == sorted(stored._key("big", (i,)) for i in (2, 3))


_PROCESS = """
import json, sys
import jax.numpy as jnp, numpy as np
from uavsearch import compiled, stored
from tests.test_stored import _chain, traced

compiled.use_persistent_cache(min_compile_s=0)
stored.enable()
x = jnp.linspace(0.0, 1.0, 64)
plain = _chain(x, 3)["y"] if sys.argv[1] != "kept" else None
kept = stored.call(_chain, (x, 3), static_argnums=(1,))["y"] if sys.argv[1] != "plain" else plain
print(json.dumps({"traced": len(traced), "kept": np.asarray(kept).tolist(),
                  "plain": None if plain is None else np.asarray(plain).tolist()}))
"""


def test_a_later_process_runs_the_kept_executable_even_where_the_persistent_cache_compiled_it(tmp_path):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("JAX_COMPILATION_CACHE", "JAX_PERSISTENT"))}
    env[compiled.CACHE_ENV] = str(tmp_path / "cache")

    def run(mode):
        done = subprocess.run([sys.executable, "-c", _PROCESS, mode], env=env, capture_output=True, text=True, cwd=ROOT,
                              timeout=180)  # fmt: skip
        assert done.returncode == 0, done.stderr
        return json.loads(done.stdout.strip().splitlines()[-1])

    cached = run("plain")  # the persistent cache holds the program now
    first = run("both")  # run from the persistent cache, then traced and compiled anew and kept
    second = run("kept")
    assert cached["traced"] == 1 and first["traced"] == 2 and second["traced"] == 0
    assert cached["plain"] == first["plain"] == first["kept"] == second["kept"]


def test_xla_flags_are_part_of_what_a_kept_result_depends_on(monkeypatch):
    """XLA's flags change the compiled code (an -O0 build rounds otherwise): a result kept under other flags
    is not read back."""
    monkeypatch.delenv("XLA_FLAGS", raising=False)
    plain = stored.fingerprint.__wrapped__()
    monkeypatch.setenv("XLA_FLAGS", "--xla_backend_optimization_level=0")
    assert stored.fingerprint.__wrapped__() != plain
    monkeypatch.delenv("XLA_FLAGS")
    assert stored.fingerprint.__wrapped__() == plain
