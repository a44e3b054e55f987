"""Shared fixtures: small parameter sets and a state builder for hand-made situations; an optional XLA
compilation cache for the whole run.

Most of the suite's time is XLA compiling. JAX reuses a program within a process; its persistent
compilation cache, which could also share programs between the workers and across runs, is off by
default (two full runs with it aborted in a cache write, `executable.serialize()`, where runs without
it crashed in a compilation: most likely both the mapping limit below, which runs without it were
seen to reach). `UAVSEARCH_TEST_JAX_CACHE=DIR` turns the cache on and keeps it in DIR across runs;
it is set in the environment before JAX is imported, so spawned workers (pinned jobs, Ray) use it too,
and a size limit turns on JAX's file lock, so one worker never reads an entry another is still
writing. A cached executable is the compiled program itself, so results are bitwise those of a fresh
compilation.

After each test, JAX's compiled programs are dropped if the worker holds more than a share of the
kernel's memory-mapping limit (`uavsearch.compiled`): kept alive, the thousands of programs one worker
compiles over the suite pass it, and the next compilation dies in native code (a segfault or an
abort, at whichever test comes next; this was the crash of earlier full runs).
"""

from __future__ import annotations

import os

_KEPT = os.environ.get("UAVSEARCH_TEST_JAX_CACHE")
if _KEPT:
    os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", _KEPT)
    os.environ.setdefault("JAX_COMPILATION_CACHE_MAX_SIZE", str(16 << 30))  # a limit turns on the file lock
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")  # the many small programs add up too
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES", "0")

import pytest  # noqa: E402

from uavsearch.compiled import release_if_crowded  # noqa: E402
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


@pytest.fixture(autouse=True)
def _release_compiled():
    """After each test, drop the compiled programs if the worker holds too many (see the module's docstring)."""
    yield
    release_if_crowded()
