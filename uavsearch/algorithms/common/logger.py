"""Metrics to JSONL (always) and TensorBoard (by default), one record per logging point."""

from __future__ import annotations

import json
import math
import pathlib
import shutil


class MetricsLogger:
    """Append {"step": s, name: value, ...} lines to metrics.jsonl and scalars to tb/."""

    def __init__(self, run_dir: pathlib.Path, tensorboard: bool = True):
        """Open the run's logs for appending."""
        self.path = run_dir / "metrics.jsonl"
        self.writer = None
        if tensorboard:
            from tensorboardX import SummaryWriter

            self.writer = SummaryWriter(str(run_dir / "tb"))

    def truncate_after(self, step: int) -> None:
        """Drop records past `step` (written after the checkpoint a resumed run starts from)."""
        if not self.path.exists():
            return
        keep = [ln for ln in self.path.read_text().splitlines() if ln and json.loads(ln)["step"] <= step]
        self.path.write_text("".join(ln + "\n" for ln in keep))

    def log(self, step: int, metrics: dict) -> None:
        """Write one record; non-finite values are written as null and are a bug upstream."""
        clean = {k: (float(v) if math.isfinite(float(v)) else None) for k, v in metrics.items()}
        with open(self.path, "a") as f:
            f.write(json.dumps({"step": step, **clean}) + "\n")
        if self.writer is not None:
            for k, v in clean.items():
                if v is not None:
                    self.writer.add_scalar(k, v, step)
            self.writer.flush()

    def close(self) -> None:
        """Close TensorBoard's writer."""
        if self.writer is not None:
            self.writer.close()


def read(run_dir: pathlib.Path) -> list[dict]:
    """All records of a run's metrics.jsonl."""
    path = pathlib.Path(run_dir) / "metrics.jsonl"
    return [json.loads(ln) for ln in path.read_text().splitlines() if ln] if path.exists() else []


def copy_record(run_dir: pathlib.Path, dest: pathlib.Path) -> None:
    """Copy a run's config.json and metrics.jsonl into dest (created): what redraws its curves."""
    dest = pathlib.Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    for name in ("config.json", "metrics.jsonl"):
        shutil.copy(pathlib.Path(run_dir) / name, dest / name)
