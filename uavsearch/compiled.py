"""Compiled programs: kept across processes on disk, and within what the kernel allows in a long process.

`use_persistent_cache` turns on JAX's persistent compilation cache in a user cache directory, so a
repeated command or test run reads its programs back instead of compiling them again (a cached
executable is the compiled program itself: results are bitwise a fresh compilation's).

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
import hashlib
import os
import pathlib

DEFAULT_LIMIT = 65530  # Linux's default vm.max_map_count
SHARE = 0.4  # of the limit: what one test file of seven tiny trainings added (about 27k mappings) still fits
CACHE_ENV = "UAVSEARCH_JAX_CACHE"  # a directory for the persistent cache, or "off"
CACHE_MAX_BYTES = 4 << 30  # least recently used entries go beyond this (a limit also turns on JAX's file lock)


def cache_dir() -> pathlib.Path | None:
    """Where compiled programs persist: $UAVSEARCH_JAX_CACHE, else ($XDG_CACHE_HOME or ~/.cache)/uavsearch/jax;
    None when the variable says off ("off", "0", "none" or empty)."""
    given = os.environ.get(CACHE_ENV)
    if given is not None:
        return None if given.strip().lower() in ("", "0", "off", "none", "false") else pathlib.Path(given).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or pathlib.Path.home() / ".cache"
    return pathlib.Path(base) / "uavsearch" / "jax"


def use_persistent_cache(min_compile_s: float = 0.0) -> pathlib.Path | None:
    """Turn on JAX's persistent compilation cache in `cache_dir()` for programs that took at least
    `min_compile_s` to compile (0: every one), in this process and the processes it starts (through the
    environment); returns the directory, or None when it is off. Call it before the first compilation.
    A cache already on (JAX_COMPILATION_CACHE_DIR, an earlier call) is kept as it is. Safe under
    concurrent processes: an entry is written and read under JAX's file lock, and its key holds the
    program, the compiler options, the backend and the jax/jaxlib versions."""
    import jax

    if jax.config.jax_compilation_cache_dir:
        return pathlib.Path(jax.config.jax_compilation_cache_dir)
    where = cache_dir()
    if where is None:
        return None
    os.environ.update({"JAX_COMPILATION_CACHE_DIR": str(where), "JAX_COMPILATION_CACHE_MAX_SIZE": str(CACHE_MAX_BYTES),
                       "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": str(float(min_compile_s)),
                       "JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES": "0"})  # the processes this one starts
    jax.config.update("jax_compilation_cache_dir", str(where))
    jax.config.update("jax_compilation_cache_max_size", CACHE_MAX_BYTES)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", float(min_compile_s))
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return where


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


def host_key() -> str:
    """What XLA's CPU code depends on here: the architecture, jaxlib's version and a hash of the CPU's
    instruction-set extensions (vector, matrix and fused-multiply units)."""
    import platform

    import jaxlib

    flags = set()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith(("flags", "Features")):
                    flags = set(line.split(":", 1)[1].split())
                    break
    except OSError:
        pass
    isa = sorted(x for x in flags if x.startswith(("sse", "ssse", "avx", "amx", "fma", "f16c", "asimd", "sve", "neon")))
    return f"{platform.machine()}-jaxlib{jaxlib.__version__}-{hashlib.sha256(' '.join(isa).encode()).hexdigest()[:12]}"
