"""Dropping compiled programs when they crowd the process's memory mappings (`uavsearch.compiled`)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax._src import monitoring

from uavsearch import compiled


def _program():
    """A small jitted program, and how many times XLA has compiled it so far."""
    count = []

    def listen(event, duration, fun_name=None, **_):
        if event == "/jax/core/compile/backend_compile_duration" and fun_name == "jit(_chain)":
            count.append(1)

    monitoring.register_event_duration_secs_listener(listen)

    @jax.jit
    def _chain(x):
        return jnp.cumsum(jnp.sin(x) * 1.5) @ jnp.cos(x)

    return _chain, count, lambda: monitoring.unregister_event_duration_listener(listen)


@pytest.mark.skipif(compiled.mappings() is None, reason="no /proc/self/maps here")
def test_release_frees_mappings_and_programs_recompile_to_the_same_result():
    f, count, done = _program()
    try:
        x = jnp.linspace(0.0, 1.0, 64)
        first = np.asarray(f(x))
        held = compiled.mappings()
        assert not compiled.release_if_crowded(share=1.0)  # a process never holds more than its limit
        f(x)
        assert len(count) == 1  # still compiled
        assert compiled.release_if_crowded(share=0.0)
        assert compiled.mappings() < held  # the executable's code mappings are gone
        again = np.asarray(f(x))
        assert len(count) == 2  # compiled anew
        np.testing.assert_array_equal(again, first)
    finally:
        done()


def test_the_limit_is_the_kernels():
    try:
        expected = int(open("/proc/sys/vm/max_map_count").read())
    except OSError:
        expected = compiled.DEFAULT_LIMIT
    assert compiled.map_limit() == expected


def test_the_cache_directory_follows_the_variable(monkeypatch, tmp_path):
    monkeypatch.delenv(compiled.CACHE_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert compiled.cache_dir() == tmp_path / "xdg" / "uavsearch" / "jax"
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path / "mine"))
    assert compiled.cache_dir() == tmp_path / "mine"
    for off in ("off", "OFF", "0", "none", ""):
        monkeypatch.setenv(compiled.CACHE_ENV, off)
        assert compiled.cache_dir() is None


_PROCESS = """
import json, sys
import jax, jax.numpy as jnp
from jax._src import monitoring
from uavsearch.compiled import use_persistent_cache

hits = []
monitoring.register_event_listener(lambda event, **_: hits.append(1) if event == "/jax/compilation_cache/cache_hits" else None)
where = use_persistent_cache(min_compile_s=0)
y = jax.jit(lambda x: jnp.cumsum(jnp.sin(x) * 1.5) @ jnp.cos(x))(jnp.linspace(0.0, 1.0, 64))
print(json.dumps({"dir": where and str(where), "hits": len(hits), "y": float(y)}))
"""


def _fresh_process(env_value: str) -> dict:
    """What a fresh process that compiles one small program reports, under UAVSEARCH_JAX_CACHE=env_value."""
    import json
    import os
    import subprocess
    import sys

    env = {**os.environ, compiled.CACHE_ENV: env_value}
    env = {k: v for k, v in env.items() if not k.startswith("JAX_COMPILATION_CACHE") and not k.startswith("JAX_PERSISTENT")}
    done = subprocess.run([sys.executable, "-c", _PROCESS], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_a_second_process_reads_the_program_back_and_off_writes_nothing(tmp_path):
    where = tmp_path / "cache"
    first, second = _fresh_process(str(where)), _fresh_process(str(where))
    assert first["dir"] == second["dir"] == str(where)
    assert first["hits"] == 0 and second["hits"] >= 1 and first["y"] == second["y"]  # linspace is a program too
    assert any(where.iterdir())
    off = _fresh_process("off")
    assert off["dir"] is None and off["hits"] == 0 and off["y"] == first["y"]
