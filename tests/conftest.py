"""Shared fixtures: small parameter sets and a state builder for hand-made situations; the persistent
XLA compilation cache for the whole run.

Most of the suite's time is XLA compiling. JAX reuses a program within a process; its persistent
compilation cache (`uavsearch.compiled.use_persistent_cache`, the one the commands use) also shares
programs between the workers and across runs: on by default in the user cache directory, every program
cached however quickly it compiled, `UAVSEARCH_JAX_CACHE=DIR` to move it, `=off` to run without. It is
set in the environment before anything compiles, so spawned workers (pinned jobs, Ray) use it too. A
cached executable is the compiled program itself, so results are bitwise those of a fresh compilation.

After each test, JAX's compiled programs are dropped if the worker holds more than a share of the
kernel's memory-mapping limit (`uavsearch.compiled`): kept alive, the thousands of programs one worker
compiles over the suite pass it, and the next compilation dies in native code (a segfault or an
abort, at whichever test comes next; this was the crash of earlier full runs).
"""

from __future__ import annotations

from uavsearch import stored
from uavsearch.compiled import release_if_crowded, use_persistent_cache

use_persistent_cache(min_compile_s=0)  # the many small programs add up too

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


@pytest.fixture(autouse=True)
def _release_compiled():
    """After each test, drop the compiled programs if the worker holds too many (see the module's docstring),
    and stop keeping results (`uavsearch.stored`) that a command run in the test kept."""
    yield
    release_if_crowded()
    stored.disable()  # a command run in this process (`cli.main`) turned it on for the commands alone
