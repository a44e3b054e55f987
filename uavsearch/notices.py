"""One-line warnings to the user on stderr: a run that goes on, but not as the user may think."""

from __future__ import annotations

import sys


def warn(message: str) -> None:
    """Print 'warning: message' on one line of stderr."""
    print(f"warning: {message}", file=sys.stderr, flush=True)
