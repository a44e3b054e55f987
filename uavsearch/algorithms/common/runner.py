"""The run loop every trainer shares: chunks of jitted steps, evaluation, logging, checkpoints, resume.

A run directory holds config.json, metrics.jsonl, tb/, and checkpoints/{last,best,top}. `last` is the
whole training state (replay included) so a resumed run continues exactly; `best` holds the acting
weights of the highest evaluation success so far, and `top/step_N` those of the TOP_K highest
(the candidates that `episodes.select_checkpoint` re-evaluates on fresh episodes); a run that
starts from imitated actors also keeps them as `start`. A finished run is never overwritten (its
command again does nothing; a larger `steps` extends it), a directory made by another config is never
touched, and a damaged `last` is never replaced silently (`start_from` goes on from another
checkpoint of the run when asked).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import os
import pathlib
import platform
import time

import jax
import jax.numpy as jnp
import numpy as np

from uavsearch.algorithms.common import checkpoint, replay
from uavsearch.algorithms.common.rundir import RunDir, step_of
from uavsearch.algorithms.common.checkpoint import without_replay
from uavsearch.algorithms.common.compat import read_saved
from uavsearch.algorithms.common.logger import MetricsLogger
from uavsearch.algorithms.common.trainer import jit_run
from uavsearch.evaluation.metrics import aggregate
from uavsearch.evaluation.rollout import evaluate_weights
from uavsearch.provenance import git_commit


TOP_K = 5  # acting checkpoints kept by evaluation success, for an unbiased choice afterwards


def keep_top(run_dir: pathlib.Path, weights, step: int, success: float, k: int = TOP_K) -> None:
    """Save weights as top/step_N if their success is among the k highest so far (earlier wins ties)."""
    run = RunDir(run_dir)
    kept = sorted(((json.loads((d / "meta.json").read_text())["success_rate"], -step_of(d.name), d)
                   for d in run.tops() if (d / "meta.json").exists()), reverse=True)  # fmt: skip
    if len(kept) >= k and success <= kept[k - 1][0]:
        return
    checkpoint.save(run.top(step), weights, meta={"step": step, "success_rate": success})
    for _, _, d in kept[k - 1:]:
        for f in d.iterdir():
            f.unlink()
        d.rmdir()


class RunDirError(RuntimeError):
    """The run directory cannot be used for this config (another config, or already finished)."""


class FinishedRunError(RunDirError):
    """The run directory holds this config's run, already finished."""


class LastUnusableError(RunDirError):
    """The run's checkpoints/last cannot be read back (see `start_from`, the CLI's `--from`)."""


def run_config(trainer, seed: int) -> dict:
    """The JSON identity of a run: the trainer config and the seed (as JSON would read it back)."""
    return json.loads(json.dumps({**dataclasses.asdict(trainer.config), "seed": seed}))


def config_defaults(trainer) -> dict:
    """The JSON form of the config class's defaults (a field added later reads as its default)."""
    fields = dataclasses.fields(trainer.config)
    return json.loads(json.dumps({f.name: f.default for f in fields if f.default is not dataclasses.MISSING}))


def check_run_dir(run_dir: pathlib.Path, config: dict, defaults: dict | None = None) -> str:
    """'new', 'resume', 'extend' (a finished run's config with more steps) or raise RunDirError, writing nothing.

    A key missing from the saved config (a field added since) matches when `config` holds its default.
    The same config's finished run raises FinishedRunError; fewer steps than the saved run is an error.
    """
    cfg_path = run_dir / "config.json"
    if not cfg_path.exists():
        if run_dir.exists() and any(run_dir.iterdir()):
            raise RunDirError(f"run_dir={str(run_dir)!r} is not empty and holds no config.json; choose another")
        return "new"
    saved = {**(defaults or {}), **read_saved(json.loads(cfg_path.read_text()))}
    diff = {k: (saved.get(k), v) for k, v in config.items() if saved.get(k) != v and k != "steps"}
    diff.update({k: (v, None) for k, v in saved.items() if k not in config})
    if diff:
        shown = ", ".join(f"{k}: {a!r} there, {b!r} here" for k, (a, b) in sorted(diff.items()))
        raise RunDirError(f"run_dir={str(run_dir)!r} holds another config ({shown}); choose another run dir")
    if config["steps"] < saved["steps"]:
        raise RunDirError(f"run_dir={str(run_dir)!r} holds a run of steps={saved['steps']}; --steps {config['steps']} "
                          f"would shorten it (a run is extended, never shortened): choose another run dir")  # fmt: skip
    meta = read_last_meta(run_dir)
    if meta is None:  # last is written whole or not at all: none yet means the first chunk never ended
        return "new"
    if config["steps"] > saved["steps"]:
        return "extend"
    if meta.get("finished"):
        raise FinishedRunError(f"run_dir={str(run_dir)!r} holds this config's finished run ({meta['step']} steps); "
                               f"nothing to do (a larger --steps extends it)")  # fmt: skip
    return "resume"


def read_last_meta(run_dir: pathlib.Path) -> dict | None:
    """checkpoints/last's meta, or None before the first save (a LastUnusableError when it cannot be read)."""
    last = RunDir(run_dir).last
    checkpoint.recover(last)
    if not (last / "meta.json").exists():
        return None
    try:
        return json.loads((last / "meta.json").read_text())
    except ValueError as e:
        raise LastUnusableError(f"checkpoint file {str(last / 'meta.json')!r} is damaged ({e}); nothing was changed; "
                                f"{checkpoint.intact_note(run_dir, 'train')}") from None  # fmt: skip


def _summary(m: dict) -> dict:
    """Chunk metrics -> the logged means: episodes that ended in the chunk, losses of real updates.

    train/ metrics are per environment step; losses/ metrics are per update entry, with the bool
    "updated" saying which entries were real updates (not the zeros before the first batch).
    """
    m = {k: np.asarray(v).reshape(-1) for k, v in m.items()}
    done = m["train/done"].astype(bool)
    out = {"train/episodes": float(done.sum()), "train/reward_per_step": float(m["train/reward"].mean())}
    if done.any():
        out["train/return"] = float(m["train/return"][done].mean())
        out["train/success_rate"] = float(m["train/success"][done].mean())
        out["train/collision_departure_rate"] = float(m["train/collision_departure"][done].mean())
        out["train/length"] = float(m["train/length"][done].mean())
    updated = m["updated"].astype(bool)
    for k, v in m.items():
        if k.startswith("losses/") and updated.any():
            out[k] = float(v[updated].mean())
    return out


def _save_last(run_dir, state, step, wall, best, commits, finished=False, history=()):
    """checkpoints/last: the full state with the replay compacted."""
    meta = {"step": step, "wall_clock_s": wall, "best_success": best, "finished": finished, "commits": commits,
            "machine": f"{platform.machine()}, {platform.system()}, {jax.device_count()} {jax.default_backend()} device(s)"}  # fmt: skip
    if history:
        meta["history"] = list(history)
    extra = replay.compact(state.replay) if hasattr(state, "replay") else None
    checkpoint.save(RunDir(run_dir).last, without_replay(state), extra, meta)


def load_state(run_dir: pathlib.Path, trainer, seed: int):
    """(state, meta) of checkpoints/last, restored onto the shapes of a fresh state (nothing of `init`
    runs, so an imitating run does not imitate again). A damaged last is a LastUnusableError naming the
    file and the run's intact checkpoints."""
    template = jax.eval_shape(trainer.init, jax.random.PRNGKey(seed))
    try:
        tree, extra, meta = checkpoint.load(RunDir(run_dir).last, without_replay(template))
    except checkpoint.DamagedCheckpoint as e:
        raise LastUnusableError(f"{e}; {checkpoint.intact_note(run_dir, 'train')}") from None
    if hasattr(template, "replay"):
        tree = tree._replace(replay=replay.expand(extra, template.replay))
    return tree, meta


def restart_state(run_dir: pathlib.Path, trainer, seed: int, name: str):
    """(state, meta) going on from acting checkpoint `name` (best, start, step_N) of a run whose last is damaged:
    a fresh state of the seed with those actors, at that checkpoint's step (its critics, optimisers,
    replay and key those of the seed's start); a damaged last is kept aside as checkpoints/last.damaged."""
    found = checkpoint.intact(run_dir)  # last is not among them: train_run comes here only when it cannot be read
    if name not in found:
        raise RunDirError(f"--from {name}: no intact checkpoint of that name in {str(run_dir)!r}; "
                          f"{checkpoint.intact_note(run_dir, 'train')}")  # fmt: skip
    template = jax.eval_shape(trainer.init, jax.random.PRNGKey(seed))
    weights, _, got = checkpoint.load(RunDir(run_dir).checkpoint(name), trainer.weights(template))
    state = trainer.set_weights(trainer.init(jax.random.PRNGKey(seed)), weights)
    step = int(got["step"])
    if hasattr(state, "step"):
        state = state._replace(step=jnp.asarray(step, state.step.dtype))
    run = RunDir(run_dir)
    if run.last.exists():  # kept, never overwritten: last.damaged, last.damaged-2, ...
        names = ("last.damaged" if i == 1 else f"last.damaged-{i}" for i in itertools.count(1))
        os.replace(run.last, next(run.checkpoints / n for n in names if not (run.checkpoints / n).exists()))
    best = json.loads((run.best / "meta.json").read_text())["success_rate"] if "best" in found else -1.0
    event = {"step": step, "event": f"restarted from {name}: last was damaged; critics, optimisers and replay anew"}
    return state, {"step": step, "wall_clock_s": 0.0, "best_success": best, "history": [event]}


def train_unless_finished(trainer, run_dir: str | pathlib.Path, seed: int = 0, **kwargs) -> dict | None:
    """`train_run`, unless run_dir already holds this config's finished run: then None, and nothing is touched.

    Another config's run dir still raises RunDirError (the demo and the experiments reuse runs this way).
    """
    try:
        check_run_dir(pathlib.Path(run_dir), run_config(trainer, seed), config_defaults(trainer))
    except FinishedRunError:
        return None
    return train_run(trainer, run_dir, seed, **kwargs)


def train_run(trainer, run_dir: str | pathlib.Path, seed: int = 0, progress: bool = True,
              tensorboard: bool = True, stop_after: int | None = None, start_from: str | None = None) -> dict:  # fmt: skip
    """Train (or resume) a run to config.steps; returns the final meta. `stop_after` ends early (tests).

    A finished run of the same config with fewer steps is extended from its last checkpoint; `start_from`
    (a checkpoint name) goes on from an acting checkpoint when last is damaged (`restart_state`).
    """
    run_dir = pathlib.Path(run_dir)
    cfg, config = trainer.config, run_config(trainer, seed)
    try:
        mode = check_run_dir(run_dir, config, config_defaults(trainer))
        if mode != "new":
            state, meta = load_state(run_dir, trainer, seed)
    except LastUnusableError:
        if start_from is None:
            raise
        saved = json.loads((run_dir / "config.json").read_text())["steps"]
        mode = "extend" if cfg.steps > saved else "resume"
        state, meta = restart_state(run_dir, trainer, seed, start_from)
    else:
        if start_from is not None:
            why = "holds no run to go on from" if mode == "new" else "has an intact checkpoints/last: resume without --from"
            raise RunDirError(f"--from {start_from}: run_dir={str(run_dir)!r} {why}")
    run_dir.mkdir(parents=True, exist_ok=True)
    history = list(meta.get("history", [])) if mode != "new" else []
    if mode == "extend":
        history.append({"step": meta["step"], "event": f"extended to {cfg.steps} steps"})
        if cfg.lr_decay:
            from uavsearch.notices import warn

            warn(f"lr_decay: from step {meta['step']} the learning rates follow the schedule of a {cfg.steps}-step "
                 f"run (a step up from where the shorter run ended), so this run differs from one trained straight "
                 f"to {cfg.steps}; --no-lr-decay runs match")  # fmt: skip
    if mode != "resume":
        (run_dir / "config.json").write_text(json.dumps(config, indent=2) + "\n")
    if mode == "new":
        t0 = time.perf_counter()
        state = jax.block_until_ready(trainer.init(jax.random.PRNGKey(seed)))  # with imitation, part of training's time
        meta = {"step": 0, "wall_clock_s": time.perf_counter() - t0, "best_success": -1.0}
    state = jax.tree.map(jnp.copy, state)  # one buffer per leaf: the loop donates the state
    logger = MetricsLogger(run_dir, tensorboard)
    logger.truncate_after(-1 if mode == "new" else meta["step"])  # a new start keeps no earlier record
    run = jit_run(trainer, donate=True)
    key_eval = jax.random.fold_in(jax.random.PRNGKey(seed), 0x5EED)
    step, wall, best = meta["step"], meta["wall_clock_s"], meta["best_success"]
    # the code that runs is the code at start: one entry per (re)start whose commit differs
    commits, now = meta.get("commits", []), git_commit()
    commits = commits if commits[-1:] == [now] else commits + [now]
    end = cfg.steps if stop_after is None else min(cfg.steps, stop_after)
    bar = _progress(progress, cfg.steps, step)

    def evaluate(state, step: int, best: float) -> tuple[dict, float]:
        """(eval/ records, best success) of the acting weights at `step`, kept among the top and as best."""
        rec = evaluate_weights(jax.random.fold_in(key_eval, step), trainer.policy, trainer.weights(state),
                               trainer.env_params, cfg.eval_episodes)  # fmt: skip
        ev = aggregate(rec, trainer.env_params)
        record = {f"eval/{k}": ev[k] for k in ("success_rate", "reward_mean", "task_time_mean",
                                               "collision_departure_rate") if ev[k] is not None}  # fmt: skip
        keep_top(run_dir, trainer.weights(state), step, ev["success_rate"])
        if ev["success_rate"] > best:
            best = ev["success_rate"]
            checkpoint.save(RunDir(run_dir).best, trainer.weights(state), meta={"step": step, "success_rate": best})
        return record, best

    if mode == "new" and cfg.imitation != "none":  # the imitated actors are where training starts: keep and log them
        record, best = evaluate(state, 0, best)
        checkpoint.save(RunDir(run_dir).start, trainer.weights(state),
                        meta={"step": 0, "success_rate": record["eval/success_rate"]})  # fmt: skip
        logger.log(0, record)
    while step < end:
        n = min(cfg.eval_every - step % cfg.eval_every, end - step)
        t0 = time.perf_counter()
        state, m = run(state, n)
        jax.block_until_ready(state)
        record = _summary(m)
        step += n
        if step % cfg.eval_every == 0 or step == cfg.steps:
            ev_record, best = evaluate(state, step, best)
            record.update(ev_record)
        dt = time.perf_counter() - t0
        wall += dt
        record["train/steps_per_s"] = n / dt
        logger.log(step, record)
        _save_last(run_dir, state, step, round(wall, 1), best, commits, finished=step == cfg.steps, history=history)
        bar(step, record)
    logger.close()
    bar(None, None)
    return RunDir(run_dir).last_meta()


def _progress(enabled: bool, total: int, start: int):
    """A callback (step, record) drawing a rich progress bar; (None, None) closes it."""
    if not enabled:
        return lambda step, record: None
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    bar = Progress(TextColumn("[bold]train"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                   TextColumn("{task.fields[info]}"), TimeRemainingColumn())  # fmt: skip
    bar.start()
    task = bar.add_task("train", total=total, completed=start, info="")

    def update(step, record):
        if step is None:
            bar.stop()
            return
        info = f"{record['train/steps_per_s']:.0f} steps/s"
        if "eval/success_rate" in record:
            info += f", eval success {record['eval/success_rate']:.2f}"
        bar.update(task, completed=step, info=info)

    return update
