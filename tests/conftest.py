"""Shared fixtures: small parameter sets and a state builder for hand-made situations; one XLA
compilation cache for the whole run.

Most of the suite's time is XLA compiling, and many tests compile the same programs (the same
environment rollouts, the tiny trainers): JAX's persistent compilation cache, pointed at one
directory for the run, XLA-compiles each of them once (each test still traces its own). The
directory is a fresh temporary one that is removed at the end, so every run starts cold as on a
clean clone; `UAVSEARCH_TEST_JAX_CACHE=DIR` keeps one across runs instead. It is set in the
environment before JAX is imported, so spawned workers (pinned jobs, Ray) use it too. A cached
executable is the compiled program itself, so results are bitwise those of a fresh compilation
(the recorded digests of tests/bitwise.py hold). Under pytest-xdist (`make test` runs `-n auto`) the
workers inherit the directory from the controlling process, which alone makes and removes it; a
size limit turns on JAX's file lock, so one worker never reads an entry another is still writing.
"""

from __future__ import annotations

import os
import shutil
import tempfile

_KEPT = os.environ.get("UAVSEARCH_TEST_JAX_CACHE")
_WORKER = "PYTEST_XDIST_WORKER" in os.environ  # an xdist worker: the controller made the cache
_OWNED = not (_KEPT or _WORKER or "JAX_COMPILATION_CACHE_DIR" in os.environ)
if _OWNED:
    os.environ["JAX_COMPILATION_CACHE_DIR"] = tempfile.mkdtemp(prefix="uavsearch-jax-cache-")
elif _KEPT:
    os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", _KEPT)
os.environ.setdefault("JAX_COMPILATION_CACHE_MAX_SIZE", str(16 << 30))  # a limit turns on the file lock
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")  # the many small programs add up too
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES", "0")

import pytest  # noqa: E402

from uavsearch.env import make  # noqa: E402
from uavsearch.env.params import EnvParams  # noqa: E402


def pytest_unconfigure(config):
    """Remove the run's temporary compilation cache (not a kept or inherited one)."""
    if _OWNED:
        shutil.rmtree(os.environ["JAX_COMPILATION_CACHE_DIR"], ignore_errors=True)


@pytest.fixture(scope="session")
def s0():
    """S0 with the evasive evader."""
    return make("S0", "evasive")


@pytest.fixture(scope="session")
def open_params():
    """S0's searchers and rules in an area without obstacles."""
    return EnvParams(evader="evasive")
