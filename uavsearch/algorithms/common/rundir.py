"""A run directory's layout, and a policy named on the command line, each parsed once.

A run directory holds config.json, metrics.jsonl, tb/ and checkpoints/: last (the whole state),
best (the best-evaluated actors), start (the imitated actors training began from) and top/step_N (the
acting checkpoints kept by evaluation success). `RunDir` names each of them; `PolicySpec` reads
`heuristic`, `random`, `pretrained:NAME` or `RUN[:best|last|start|step_N]`. A report directory
(`report_run`'s output, committed under results/: config.json and checkpoint/, the checkpoint the report
chose) reads as a run whose best is that checkpoint, so a clean clone evaluates every committed report;
`keep_chosen` makes one (`report_run` and `reproduce` both keep their chosen checkpoints so).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import pathlib
import shutil

CHECKPOINTS = ("best", "last", "start")  # and step_N, a top checkpoint


def is_step(name: str) -> bool:
    """Whether `name` is a top checkpoint's, step_N."""
    return name.startswith("step_") and name[len("step_"):].isdigit()


def step_of(name: str) -> int:
    """N of step_N."""
    return int(name[len("step_"):])


def seed_dir(root, seed: int) -> pathlib.Path:
    """ROOT/seed_S: seed S's run directory among those `train --num-seeds` writes under ROOT."""
    return pathlib.Path(root) / f"seed_{seed}"


def seeds_under(root) -> list[int]:
    """The seeds of ROOT's seed_S run directories, in order."""
    return sorted(int(d.name[len("seed_"):]) for d in pathlib.Path(root).glob("seed_*") if d.name[len("seed_"):].isdigit())


@dataclasses.dataclass(frozen=True)
class RunDir:
    """The paths of one run directory."""

    path: pathlib.Path

    @property
    def config(self) -> pathlib.Path:
        """config.json."""
        return self.path / "config.json"

    @property
    def checkpoints(self) -> pathlib.Path:
        """checkpoints/."""
        return self.path / "checkpoints"

    @property
    def last(self) -> pathlib.Path:
        """checkpoints/last: the whole state."""
        return self.checkpoints / "last"

    @property
    def best(self) -> pathlib.Path:
        """checkpoints/best: the best-evaluated actors."""
        return self.checkpoints / "best"

    @property
    def start(self) -> pathlib.Path:
        """checkpoints/start: the imitated actors training began from."""
        return self.checkpoints / "start"

    @property
    def top_dir(self) -> pathlib.Path:
        """checkpoints/top."""
        return self.checkpoints / "top"

    def top(self, step: int) -> pathlib.Path:
        """checkpoints/top/step_N."""
        return self.top_dir / f"step_{step}"

    def tops(self) -> list[pathlib.Path]:
        """The top checkpoints' directories, oldest step first."""
        return sorted((d for d in self.top_dir.glob("step_*") if is_step(d.name)), key=lambda d: step_of(d.name))

    @property
    def reported(self) -> pathlib.Path:
        """checkpoint/: a report directory's chosen checkpoint."""
        return self.path / "checkpoint"

    def checkpoint(self, name: str) -> pathlib.Path:
        """The directory of checkpoint `name`: best, last, start or step_N (ValueError otherwise); a report
        directory's best is its chosen checkpoint."""
        if name == "best" and not self.checkpoints.is_dir() and self.reported.is_dir():
            return self.reported
        if is_step(name):
            return self.top(step_of(name))
        if name not in CHECKPOINTS:
            raise ValueError(f"checkpoint={name!r} is unknown; valid: {', '.join(CHECKPOINTS)}, step_N")
        return self.checkpoints / name

    def last_meta(self) -> dict:
        """checkpoints/last/meta.json."""
        return json.loads((self.last / "meta.json").read_text())

    @property
    def finished(self) -> bool:
        """Whether last says its training finished."""
        meta = self.last / "meta.json"
        return meta.exists() and bool(json.loads(meta.read_text()).get("finished"))


@dataclasses.dataclass(frozen=True)
class PolicySpec:
    """A policy as the command line names it: scripted, shipped in the package, or a run's checkpoint."""

    kind: str  # "scripted", "pretrained" or "run"
    name: str  # the policy's name, the pretrained policy's name, or the run directory
    checkpoint: str = "best"  # of a run (a pretrained policy is its best)

    @staticmethod
    def parse(text: str, scripted=("heuristic", "random"), prefix: str = "pretrained:") -> "PolicySpec":
        """Read `heuristic`, `random`, `pretrained:NAME` or `RUN[:best|last|start|step_N]` (ValueError names a bad one)."""
        if text in scripted:
            return PolicySpec("scripted", text)
        if text.startswith(prefix):
            return PolicySpec("pretrained", text[len(prefix):])
        path, _, which = text.partition(":")
        which = which or "best"
        if which not in CHECKPOINTS and not is_step(which):
            raise ValueError(f"checkpoint={which!r} in {text!r} is unknown; valid: {', '.join(CHECKPOINTS)}, step_N")
        return PolicySpec("run", path, which)

    @property
    def run(self) -> RunDir:
        """The run directory of a run's checkpoint."""
        return RunDir(pathlib.Path(self.name))


def checkpoint_digests(config: pathlib.Path, checkpoint: pathlib.Path) -> dict[str, str]:
    """{path under a report directory: sha256} of a config.json and a checkpoint directory's files: what an
    episode of that checkpoint depends on, the same for a run's checkpoint and for its kept copy."""
    files = {"config.json": config, **{f"checkpoint/{p.relative_to(checkpoint)}": p
                                       for p in sorted(checkpoint.rglob("*")) if p.is_file()}}  # fmt: skip
    return {name: hashlib.sha256(p.read_bytes()).hexdigest() for name, p in files.items() if p.is_file()}


def keep_chosen(chosen: str, dest: str | pathlib.Path) -> pathlib.Path | None:
    """Make `dest` a report directory of the run checkpoint `chosen` (RUN:NAME, as `select_checkpoint` names
    it): the run's config.json and, in dest/checkpoint/, the checkpoint's files (an acting checkpoint: the
    actors' weights alone, 0.1-0.3 MB); dest's other files are left alone. Returns dest. A copy there of the
    same files is left untouched; with the run not on this machine, an earlier copy is returned as it is
    (None if there is none). The checkpoint is copied whole beside, then moved in: never half of one."""
    spec, dest = PolicySpec.parse(chosen), pathlib.Path(dest)
    run, kept = spec.run, RunDir(dest).reported
    source = run.checkpoint(spec.checkpoint)
    if not source.is_dir():
        return dest if kept.is_dir() else None
    if kept.is_dir() and checkpoint_digests(dest / "config.json", kept) == checkpoint_digests(run.config, source):
        return dest
    tmp = dest / "checkpoint.tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    shutil.copytree(source, tmp)  # makes dest too
    if kept.exists():
        shutil.rmtree(kept)
    tmp.replace(kept)
    shutil.copy(run.config, dest / "config.json")
    return dest
