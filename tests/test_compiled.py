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
