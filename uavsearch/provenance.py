"""Where a committed result came from: the git commit of the code that ran."""

from __future__ import annotations

import os
import platform
import subprocess
from pathlib import Path

# The package's own directory, not the caller's: an editable install imports its checkout whatever the
# working directory, so a commit read from the working directory can name code that did not run.
PACKAGE_DIR = Path(__file__).resolve().parent


def git_commit(where: Path | str = PACKAGE_DIR) -> str:
    """Short commit of the checkout holding `where` (the imported package by default), '+dirty' if
    tracked files differ, 'unknown' outside a checkout (an installed, non-editable package)."""
    run = {"cwd": where, "stderr": subprocess.DEVNULL}
    try:
        head = subprocess.check_output(["git", "rev-parse", "--short", "HEAD"], text=True, **run).strip()
        dirty = subprocess.call(["git", "diff", "--quiet", "HEAD"], **run) != 0
        return head + ("+dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def unchanged_since(commit: str, paths, where: Path | str = PACKAGE_DIR) -> bool:
    """Whether the files under `paths` (of the checkout holding `where`) are today what they were at `commit`:
    nothing changed since, committed or not (a '+dirty' or 'unknown' commit, or a path git does not track, as
    an ignored run directory or one outside the checkout: never)."""
    if commit in ("", "unknown") or commit.endswith("+dirty"):
        return False
    paths = [str(Path(p).resolve()) for p in paths]
    quiet = {"cwd": where, "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    try:
        tracked = all(subprocess.call(["git", "ls-files", "--error-unmatch", "--", p], **quiet) == 0 for p in paths)
        return tracked and subprocess.call(["git", "diff", "--quiet", commit, "--", *paths], **quiet) == 0
    except OSError:
        return False


LIBRARIES = ("jax", "jaxlib", "flax", "optax", "numpy", "flashbax")  # they trace, compile and compute a result


def libraries() -> dict[str, str]:
    """{name: installed version ('none' if absent)} of the libraries a result's numbers depend on."""
    from importlib import metadata

    out = {}
    for name in LIBRARIES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "none"
    return out


def machine() -> str:
    """What a result was computed on: architecture, system, cores, JAX's devices and `compiled.host_key()` (the
    CPU's instruction sets decide XLA's code, so the last float of a result; docs/testing.md), and XLA_FLAGS
    where they are set."""
    import jax

    from uavsearch.compiled import host_key

    flags = os.environ.get("XLA_FLAGS", "")
    return (f"{platform.machine()}, {platform.system()}, {os.cpu_count()} cores, {jax.device_count()} "
            f"{jax.default_backend()} device(s), host {host_key()}" + (f", XLA_FLAGS={flags}" if flags else ""))


def stamp(prefix: str = "") -> dict[str, object]:
    """The machine and the library versions for a result's metadata, each key led by `prefix`."""
    return {f"{prefix}machine": machine(), f"{prefix}libraries": libraries()}
