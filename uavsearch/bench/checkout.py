"""A checkout of another commit for benchmarks that time the code before a change beside the code after."""

from __future__ import annotations

import pathlib
import subprocess


def base_checkout(root: pathlib.Path, rev: str, given: str | None = None) -> pathlib.Path:
    """`given` if one is named, else a detached git worktree of `rev` of the repository at `root`,
    made under /tmp once and reused."""
    if given:
        return pathlib.Path(given)
    path = pathlib.Path(f"/tmp/uavsearch-base-{rev}")
    if not path.exists():
        subprocess.run(["git", "-C", str(root), "worktree", "add", "--detach", str(path), rev], check=True,
                       capture_output=True)  # fmt: skip
    return path
