"""Keeping a long process's compiled programs within what the kernel allows.

Every live XLA:CPU executable keeps its machine code in memory mappings, hundreds of them for a
training loop or an evaluation (and a few for every op run eagerly). JAX keeps the executables
of every program it has compiled, so a process that trains or evaluates many configurations one
after another (a test worker, a reproduction worker) gathers mappings until it passes the
kernel's per-process limit (`vm.max_map_count`, 65530 by default); the next compilation then
dies in native code (a segfault or an abort, at whichever program comes next). `release_if_crowded`
drops JAX's compiled programs once the process holds more than a share of that limit: later
calls recompile what they need, with results bitwise those of the first compilation.
"""

from __future__ import annotations

import gc
import pathlib

DEFAULT_LIMIT = 65530  # Linux's default vm.max_map_count
SHARE = 0.4  # of the limit: what one test file of seven tiny trainings added (about 27k mappings) still fits


def map_limit() -> int:
    """The kernel's limit on one process's memory mappings (the Linux default where it cannot be read)."""
    try:
        return int(pathlib.Path("/proc/sys/vm/max_map_count").read_text())
    except (OSError, ValueError):
        return DEFAULT_LIMIT


def mappings() -> int | None:
    """How many memory mappings this process holds (None where /proc is not there)."""
    try:
        with open("/proc/self/maps", "rb") as f:
            return sum(1 for _ in f)
    except OSError:
        return None


def release_if_crowded(share: float = SHARE) -> bool:
    """Drop JAX's compiled programs if this process holds more than `share` of its mapping limit;
    True if it did."""
    held = mappings()
    if held is None or held <= share * map_limit():
        return False
    import jax

    jax.clear_caches()
    gc.collect()
    return True
