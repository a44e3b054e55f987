"""Shared fixtures: small parameter sets and a state builder for hand-made situations; an optional XLA
compilation cache for the whole run.

Most of the suite's time is XLA compiling, and many tests compile the same programs. JAX's persistent
compilation cache could XLA-compile each of them once across tests, but with jax 0.10.2 a cache write
(`executable.serialize()`) aborted the whole process twice in full runs, at different tests, each of
which passes alone, so the suite compiles in memory only by default (JAX still reuses a program
within a process). `UAVSEARCH_TEST_JAX_CACHE=DIR` turns the cache on and keeps it in DIR across runs;
it is set in the environment before JAX is imported, so spawned workers (pinned jobs, Ray) use it too,
and a size limit turns on JAX's file lock, so one worker never reads an entry another is still
writing. A cached executable is the compiled program itself, so results are bitwise those of a fresh
compilation.
"""

from __future__ import annotations

import gc
import os

_KEPT = os.environ.get("UAVSEARCH_TEST_JAX_CACHE")
if _KEPT:
    os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", _KEPT)
    os.environ.setdefault("JAX_COMPILATION_CACHE_MAX_SIZE", str(16 << 30))  # a limit turns on the file lock
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")  # the many small programs add up too
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES", "0")

import jax  # noqa: E402
import pytest  # noqa: E402

from uavsearch.env import make  # noqa: E402
from uavsearch.env.params import EnvParams  # noqa: E402


@pytest.fixture(scope="session")
def s0():
    """S0 with the evasive evader."""
    return make("S0", "evasive")


@pytest.fixture(scope="session")
def open_params():
    """S0's searchers and rules in an area without obstacles."""
    return EnvParams(evader="evasive")


@pytest.fixture(scope="module", autouse=True)
def _release_executables():
    """Drop the compiled programs of a test file once it is done (see the module's docstring)."""
    yield
    jax.clear_caches()
    gc.collect()
