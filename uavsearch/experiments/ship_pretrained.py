"""Ship a report's chosen checkpoint in the package as `pretrained:NAME`.

    python -m uavsearch.experiments.ship_pretrained --report results/x/report_s0 --name ngasac-evasive

Run it where report_run ran (the report names its run by a path relative to there); the run's
checkpoints must still be on this machine. Copies the run's config.json, the chosen checkpoint
and the report (metrics.json, table.md) to uavsearch/pretrained/NAME/ (see algorithms/pretrained.py).
"""

from __future__ import annotations

import dataclasses

import tyro

from uavsearch.algorithms import pretrained


@dataclasses.dataclass(frozen=True)
class Args:
    """Which report to ship and under what name."""

    report: str
    """a report_run output directory"""
    name: str
    """the name users load it by: pretrained:NAME"""
    runs_root: str = "."
    """the directory the report's run path is relative to"""
    force: bool = False
    """replace a shipped policy of the same name"""


def main(argv=None) -> None:
    """Copy the report's chosen checkpoint into the package."""
    a = tyro.cli(Args, args=argv, prog="python -m uavsearch.experiments.ship_pretrained")
    try:
        out = pretrained.ship(a.report, a.name, runs_root=a.runs_root, force=a.force)
    except (ValueError, FileExistsError, FileNotFoundError) as e:
        raise SystemExit(f"error: {e}") from None
    print(f"shipped {a.report} as {pretrained.PREFIX}{a.name} in {out}")


if __name__ == "__main__":
    main()
