"""Wall-clock from a training command's start to its first policy that works, as a user meets it.

    python benchmarks/time_to_policy.py --trainings mappo:dagger ngasac:none --evaders random --seeds 0 1 2 --jobs 2 --out benchmarks/results/time_to_policy.json

Each training is a fresh `uavsearch train --algo A --scenario S0 --evader E --seed S --imitation I
--eval-episodes N` process (`--eval-episodes 300` by default: each evaluation of the run loop is then on
300 fresh episodes, `fold_in(key, step)`, and keeps its weights as a checkpoint candidate), with every
other option at the algorithm's default unless given after `--`. Its metrics.jsonl is read as it grows;
the time of an evaluation is when its line appears, counted from the process's start (imports,
compilation and any imitation start included). A training stops as soon as an evaluation reaches the
heuristic's bar (below), or at its last step, or at `--limit-min`.

Two bars, both reported: success >= `--threshold` (0.9), and success >= max(threshold, the heuristic's
success on `--heuristic-episodes` episodes of S0 with that evader). Per (training, evader): each seed's
seconds to each bar (None where not reached), and the median over seeds counting a seed that never
reached a bar as infinitely slow (None when half or more did not). With `--jobs 2` two trainings run at
once, each pinned to its own core (as `reproduce --jobs 2`); `--cache fresh` (default) gives every
training an empty compilation cache of its own, as on a first use, `user` the user's cache.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import queue
import statistics
import subprocess
import sys
import tempfile
import threading
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _evaluations(metrics: pathlib.Path, seen: int) -> tuple[list[dict], int]:
    """The evaluation records among metrics.jsonl's complete lines after the first `seen` bytes."""
    if not metrics.exists():
        return [], seen
    data = metrics.read_bytes()[seen:]
    end = data.rfind(b"\n") + 1  # a line still being written is read next time
    records = [json.loads(line) for line in data[:end].splitlines() if line.strip()]
    return [r for r in records if "eval/success_rate" in r], seen + end


def watch(command: list[str], env: dict, metrics: pathlib.Path, bars: dict[str, float], limit_s: float,
          cores: list[int] | None, poll_s: float = 0.25) -> dict:  # fmt: skip
    """Run `command`, reading its evaluations as they appear, until the highest bar is reached, it ends or
    `limit_s` passes; returns each bar's first (seconds, step, success) and every evaluation seen."""
    start = time.perf_counter()
    pin = (lambda: os.sched_setaffinity(0, cores)) if cores else None
    proc = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, preexec_fn=pin)
    err = []
    drain = threading.Thread(target=lambda: err.append(proc.stderr.read()), daemon=True)  # a full pipe would block it
    drain.start()
    seen, evals, reached, ended = 0, [], {}, None
    while ended is None:
        done = proc.poll() is not None
        new, seen = _evaluations(metrics, seen)
        now = round(time.perf_counter() - start, 1)
        for r in new:
            evals.append({"s": now, "step": r["step"], "success": r["eval/success_rate"]})
            for bar, value in bars.items():
                if bar not in reached and r["eval/success_rate"] >= value:
                    reached[bar] = evals[-1]
        if len(reached) == len(bars):
            ended = "reached"
        elif done:
            ended = "finished" if proc.returncode == 0 else f"failed (exit {proc.returncode})"
        elif now > limit_s:
            ended = "limit"
        else:
            time.sleep(poll_s)
    if proc.poll() is None:
        proc.terminate()
        proc.wait()
    drain.join()
    out = {"ended": ended, "wall_s": round(time.perf_counter() - start, 1), "evaluations": evals, "cores": cores,
           **{f"{bar}": reached.get(bar) for bar in bars}}  # fmt: skip
    if ended.startswith("failed"):
        out["stderr_tail"] = (err[0] if err else b"").decode(errors="replace")[-2000:]
    return out


def median_or_none(values: list[float | None]) -> float | None:
    """The median with None as infinitely slow; None when that median is itself unreached."""
    m = statistics.median([float("inf") if v is None else v for v in values])
    return None if m == float("inf") else m


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trainings", nargs="+", default=["mappo:dagger", "ngasac:none"], help="ALGO:IMITATION each")
    ap.add_argument("--evaders", nargs="+", default=["random"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--threshold", type=float, default=0.9)
    ap.add_argument("--eval-episodes", type=int, default=300)
    ap.add_argument("--heuristic-episodes", type=int, default=1000)
    ap.add_argument("--limit-min", type=float, default=60.0, help="stop a training after this many minutes")
    ap.add_argument("--jobs", type=int, default=1, help="trainings at once, each pinned to its share of the cores")
    ap.add_argument("--cache", choices=("fresh", "user"), default="fresh")
    ap.add_argument("--work", default=None, help="where the run directories go (default: a temporary directory)")
    ap.add_argument("--out", default=None)
    ap.add_argument("train_args", nargs=argparse.REMAINDER, help="more `uavsearch train` options, after --")
    a = ap.parse_args()
    extra = a.train_args[1:] if a.train_args[:1] == ["--"] else a.train_args
    from uavsearch.bench.report import emit
    from uavsearch.episodes import evaluate_policy
    from uavsearch.experiments.reproduce.backends import core_groups

    t0 = time.perf_counter()
    groups = queue.Queue()
    for g in core_groups(a.jobs) if a.jobs > 1 else [None]:
        groups.put(g)
    exe = str(pathlib.Path(sys.executable).with_name("uavsearch"))
    work = pathlib.Path(a.work or tempfile.mkdtemp(prefix="time-to-policy-"))
    tasks = [(t, e, s) for t in a.trainings for e in a.evaders for s in a.seeds]
    results: dict = {}

    def name_of(task) -> str:
        training, evader, seed = task
        algo, _, imitation = training.partition(":")
        return f"{algo}_{imitation or 'none'}_{evader}_s{seed}"

    taken = [str(work / name_of(t)) for t in tasks if (work / name_of(t)).exists()]
    if taken:
        raise SystemExit(f"error: run directories already there: {', '.join(taken)}; give an empty --work")
    heuristic = {e: evaluate_policy("heuristic", "S0", e, a.heuristic_episodes, seed=0)[0]["success_rate"]
                 for e in a.evaders}  # fmt: skip

    def one(task):
        training, evader, seed = task
        algo, _, imitation = training.partition(":")
        name = name_of(task)
        run_dir = work / name
        command = [exe, "train", "--algo", algo, "--scenario", "S0", "--evader", evader, "--seed", str(seed),
                   "--imitation", imitation or "none", "--eval-episodes", str(a.eval_episodes), "--run-dir",
                   str(run_dir), "--no-progress", "--no-tensorboard", *extra]  # fmt: skip
        bars = {"threshold": a.threshold, "heuristic_bar": max(a.threshold, heuristic[evader])}
        cores = groups.get()
        try:
            with tempfile.TemporaryDirectory(prefix="uavsearch-cache-") as cache:
                env = dict(os.environ, **({"UAVSEARCH_JAX_CACHE": cache} if a.cache == "fresh" else {}))
                out = watch(command, env, run_dir / "metrics.jsonl", bars, a.limit_min * 60, cores)
        finally:
            groups.put(cores)
        results[name] = {"training": training, "evader": evader, "seed": seed, "bars": bars,
                         "command": " ".join(["uavsearch", *command[1:]]), **out}  # fmt: skip
        print(f"{name}: {out['ended']}, threshold at {out['threshold']}, heuristic bar at {out['heuristic_bar']}",
              file=sys.stderr, flush=True)  # fmt: skip

    pending = queue.Queue()
    for t in tasks:
        pending.put(t)

    def worker():
        while True:
            try:
                task = pending.get_nowait()
            except queue.Empty:
                return
            one(task)

    threads = [threading.Thread(target=worker) for _ in range(a.jobs)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    summary = {}
    for t in a.trainings:
        for e in a.evaders:
            runs = [results[n] for n in sorted(results) if (results[n]["training"], results[n]["evader"]) == (t, e)]
            summary[f"{t} {e}"] = {
                bar: {"median_s": median_or_none([r[bar] and r[bar]["s"] for r in runs]),
                      "seconds": [r[bar] and r[bar]["s"] for r in runs],
                      "steps": [r[bar] and r[bar]["step"] for r in runs]}
                for bar in ("threshold", "heuristic_bar")
            }  # fmt: skip
    out = {"summary": summary, "heuristic_success": heuristic, "threshold": a.threshold, "eval_episodes": a.eval_episodes,
           "train_args": extra, "jobs": a.jobs, "cache": a.cache, "runs": results,
           "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
           "cores_usable": sorted(os.sched_getaffinity(0))}  # fmt: skip  # e.g. under taskset
    emit(out, "benchmarks/time_to_policy.py", None, t0, False, a.out)


if __name__ == "__main__":
    main()
