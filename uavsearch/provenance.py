"""Where a committed result came from: the git commit of the working tree."""

from __future__ import annotations

import subprocess


def git_commit() -> str:
    """Short commit of the working tree, '+dirty' if tracked files differ, 'unknown' outside a checkout."""
    try:
        head = subprocess.check_output(["git", "rev-parse", "--short", "HEAD"], text=True, stderr=subprocess.DEVNULL).strip()
        dirty = subprocess.call(["git", "diff", "--quiet", "HEAD"], stderr=subprocess.DEVNULL) != 0
        return head + ("+dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
