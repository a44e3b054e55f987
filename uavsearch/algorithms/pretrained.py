"""Pretrained policies shipped in the package: `pretrained:NAME` acts like a run directory's chosen checkpoint.

Each policy is a small directory under `uavsearch/pretrained/NAME/` shaped like a run directory that
holds only its reported checkpoint: config.json (the run's), checkpoints/best/ (the weights that
`report_run` chose and evaluated), and report.json / report.md (that report: the 1000-episode
figures, the train and report commands, commits and machine). `ship` makes one from a report.
"""

from __future__ import annotations

import json
import pathlib
import shutil
from uavsearch.algorithms.common.rundir import RunDir

PREFIX = "pretrained:"
ROOT = pathlib.Path(__file__).resolve().parent.parent / "pretrained"


def names(root: pathlib.Path = ROOT) -> list[str]:
    """The shipped policies' names."""
    return sorted(d.name for d in root.glob("*") if (d / "config.json").exists()) if root.exists() else []


def run_dir(spec: str, root: pathlib.Path = ROOT) -> pathlib.Path:
    """The directory of `pretrained:NAME` (ValueError naming the valid names for an unknown one)."""
    name = spec[len(PREFIX):] if spec.startswith(PREFIX) else spec
    if name not in names(root):
        raise ValueError(f"policy={spec!r} is unknown; valid pretrained policies: "
                         f"{', '.join(PREFIX + n for n in names(root)) or 'none shipped'}")  # fmt: skip
    return root / name


def report(spec: str, root: pathlib.Path = ROOT) -> dict:
    """The report a pretrained policy was shipped with (its metrics.json)."""
    return json.loads((run_dir(spec, root) / "report.json").read_text())


def reported(spec: str, root: pathlib.Path = ROOT) -> dict:
    """The shipped checkpoint's figures in its report (the chosen column, named by the run's algo),
    with where they came from: {"success_rate", "episodes", "scenario", "evader", "seed", "train_command"}."""
    d = run_dir(spec, root)
    config, m = json.loads((d / "config.json").read_text()), report(spec, root)
    chosen = m["results"][config["algo"]]
    return {"success_rate": chosen["success_rate"], "episodes": chosen["episodes"], "scenario": config["scenario"],
            "evader": config.get("evader"), "seed": m["meta"]["eval_seed"], "train_command": m["meta"]["train_command"]}


def ship(report_dir: str | pathlib.Path, name: str, root: pathlib.Path = ROOT, runs_root: str | pathlib.Path = ".",
         force: bool = False) -> pathlib.Path:  # fmt: skip
    """Copy the checkpoint a report chose (with the run's config and the report) to root/name.

    report_dir: written by `report_run` (its metrics.json names the chosen checkpoint as 'run:which');
    runs_root: where that run path is relative to (the directory report_run ran in). An existing
    policy of that name is replaced only with force=True.
    """
    report_dir = pathlib.Path(report_dir)
    if not name or "/" in name or ":" in name:
        raise ValueError(f"name={name!r} must be a plain name (no '/' or ':')")
    out = root / name
    if out.exists() and not force:
        raise FileExistsError(f"pretrained policy {name!r} exists at {out}; pass force=True to replace it")
    metrics = json.loads((report_dir / "metrics.json").read_text())
    run, _, which = metrics["meta"]["selection"]["chosen"].partition(":")
    run = pathlib.Path(runs_root) / run
    ckpt = RunDir(run).checkpoint(which or "best")
    if not (ckpt / "state.npz").exists():
        raise FileNotFoundError(f"the chosen checkpoint {ckpt} of report {report_dir} is not on this machine")
    if out.exists():
        shutil.rmtree(out)
    shipped = RunDir(out)
    shipped.checkpoints.mkdir(parents=True)
    shutil.copy(RunDir(run).config, shipped.config)
    shutil.copytree(ckpt, shipped.best)
    shutil.copy(report_dir / "metrics.json", out / "report.json")
    shutil.copy(report_dir / "table.md", out / "report.md")
    return out
