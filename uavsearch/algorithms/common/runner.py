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
import time

import jax
import jax.numpy as jnp
import numpy as np

from uavsearch.algorithms.common import checkpoint, replay
from uavsearch.algorithms.common.rundir import RunDir, step_of
from uavsearch.algorithms.common.checkpoint import saved_tree
from uavsearch.algorithms.common.compat import read_saved
from uavsearch.algorithms.common.logger import MetricsLogger
from uavsearch.algorithms.common.trainer import jit_many, jit_run, own_world
from uavsearch.evaluation.metrics import aggregate
from uavsearch.evaluation.rollout import evaluate_weights
from uavsearch.provenance import git_commit, stamp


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
            **stamp()}  # fmt: skip
    if history:
        meta["history"] = list(history)
    extra = replay.compact(state.replay) if hasattr(state, "replay") else None
    checkpoint.save(RunDir(run_dir).last, saved_tree(state), extra, meta)


def load_state(run_dir: pathlib.Path, trainer, seed: int):
    """(state, meta) of checkpoints/last, restored onto the shapes of a fresh state (nothing of `init`
    runs, so an imitating run does not imitate again). A damaged last is a LastUnusableError naming the
    file and the run's intact checkpoints."""
    template = jax.eval_shape(trainer.init, jax.random.PRNGKey(seed))
    try:
        tree, extra, meta = checkpoint.load(RunDir(run_dir).last, saved_tree(template))
    except checkpoint.DamagedCheckpoint as e:
        raise LastUnusableError(f"{e}; {checkpoint.intact_note(run_dir, 'train')}") from None
    if hasattr(template, "replay"):
        tree = tree._replace(replay=replay.expand(extra, template.replay))
    return tree._replace(world=own_world(trainer.env)), meta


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


def standing(trainer, run_dir: pathlib.Path, seed: int) -> int:
    """The step this config's run in run_dir stands at (0 for a new one), writing nothing: a FinishedRunError
    for a finished run, a RunDirError for a directory `train_run` refuses (`check_run_dir`)."""
    mode = check_run_dir(run_dir, run_config(trainer, seed), config_defaults(trainer))
    return 0 if mode == "new" else read_last_meta(run_dir)["step"]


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
    commit = git_commit()  # the code that runs: read before the start, which with imitation takes minutes
    run = _Run(trainer, pathlib.Path(run_dir), seed, tensorboard, start_from, commit)
    if last_group(run.history) > 1:  # a group's run going on alone: its numbers are now the solo program's
        run.history.append(alone_event(run.step))
    return _loop([run], jit_run(trainer, donate=True), progress, stop_after)[0]


def train_runs(trainers, run_dirs, seeds, progress: bool = True, tensorboard: bool = True,
               stop_after: int | None = None) -> list[dict]:  # fmt: skip
    """Train (or resume) several runs in one program, vmapped over the runs; returns their final metas.

    The trainers must share their programs (`trainer.over_spec`: one algorithm config, worlds of one spec;
    seeds may differ) and their runs stand at one step (all new, or resumed from the same step); a finished
    one among them is a FinishedRunError, as `train_run` raises (`train_missing` leaves those out). Each run
    directory gets what `train_run` writes, its evaluations included; each run's wall-clock is that of the
    whole program. The vmapped program is another compilation than the solo one (and than a group of
    another size), so a run's floats differ from its solo run's by rounding, and the episodes drift apart
    as under any rounding change: a run's meta `history` names the group size it trained in.
    """
    commit = git_commit()  # the code that runs, read once before any run starts (`train_run`)
    trainers, run_dirs, seeds = list(trainers), [pathlib.Path(d) for d in run_dirs], list(seeds)
    if not len(trainers) == len(run_dirs) == len(seeds) or not trainers:
        raise ValueError(f"train_runs needs as many trainers, run dirs and seeds, at least one: got {len(trainers)}, "
                         f"{len(run_dirs)}, {len(seeds)}")  # fmt: skip
    if len({t.run for t in trainers}) != 1:
        raise ValueError("train_runs: these trainers do not share one program (another algorithm config, or worlds "
                         "of another spec); train them apart")  # fmt: skip
    if len(set(run_dirs)) != len(run_dirs):
        raise ValueError(f"train_runs: a run dir is given twice ({[str(d) for d in run_dirs]})")
    at = {d: standing(t, d, s) for t, d, s in zip(trainers, run_dirs, seeds)}  # checked before anything is written
    if len(set(at.values())) != 1:
        shown = ", ".join(f"{d}: {step}" for d, step in at.items())
        raise RunDirError(f"train_runs: these runs stand at different steps ({shown}); train them apart")
    runs = [_Run(t, d, s, tensorboard, None, commit) for t, d, s in zip(trainers, run_dirs, seeds)]
    if len(runs) > 1:  # the numbers are this program's: say so where the run's history is kept
        for r in runs:
            r.history.append(group_event(r.step, len(runs)))
    return _loop(runs, jit_many(trainers[0]), progress, stop_after)


def group_event(step: int, runs: int) -> dict:
    """The history entry of a run trained with `runs` runs in one vmapped program (`train_runs`)."""
    return {"step": step, "event": f"trained with {runs} runs in one vmapped program"}


ALONE = "trained alone"


def alone_event(step: int) -> dict:
    """The history entry of a run that trained in a group and goes on alone (`train_run`)."""
    return {"step": step, "event": ALONE}


def _group_sizes(history) -> list[int]:
    """The size of each program a run's history names, in order: N for a group of N, 1 for going on alone."""
    sizes = []
    for e in history:
        event = e.get("event", "")
        if event == ALONE:
            sizes.append(1)
        elif event.startswith("trained with "):
            sizes.append(int(event.split()[2]))
    return sizes


def last_group(history) -> int:
    """The size of the group a run's history says it trained in last (1: alone, or never in a group)."""
    sizes = _group_sizes(history)
    return sizes[-1] if sizes else 1


def group_size(history) -> int:
    """The size of the first vmapped group a run's history names (1 when it never trained in one)."""
    sizes = [n for n in _group_sizes(history) if n > 1]
    return sizes[0] if sizes else 1


def train_missing(runs, progress: bool = True, tensorboard: bool = True) -> list[list[pathlib.Path]]:
    """Train every (trainer, seed, run dir) of `runs` to its end unless that run dir holds its finished run: those
    that share one program and stand at one step together (`train_runs`); returns the run dirs of each group
    trained. Every run dir is checked (`standing`) before any trains."""
    groups: dict = {}
    for trainer, seed, run_dir in runs:
        run_dir = pathlib.Path(run_dir)
        try:
            step = standing(trainer, run_dir, seed)
        except FinishedRunError:
            continue
        groups.setdefault((trainer.run, step), []).append((trainer, seed, run_dir))
    for group in groups.values():
        trainers, seeds, dirs = zip(*group)
        train_runs(trainers, dirs, seeds, progress=progress, tensorboard=tensorboard)
    return [[d for _, _, d in g] for g in groups.values()]


class _Run:
    """One run directory in the loop: its start (new, resumed or extended), evaluations, logs and checkpoints."""

    def __init__(self, trainer, run_dir: pathlib.Path, seed: int, tensorboard: bool, start_from: str | None,
                 commit: str):  # fmt: skip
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
        self.history = list(meta.get("history", [])) if mode != "new" else []
        if mode == "extend":
            self.history.append({"step": meta["step"], "event": f"extended to {cfg.steps} steps"})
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
        self.trainer, self.run_dir, self.state = trainer, run_dir, state
        self.logger = MetricsLogger(run_dir, tensorboard)
        self.logger.truncate_after(-1 if mode == "new" else meta["step"])  # a new start keeps no earlier record
        self.key_eval = jax.random.fold_in(jax.random.PRNGKey(seed), 0x5EED)
        self.step, self.wall, self.best = meta["step"], meta["wall_clock_s"], meta["best_success"]
        # the code that runs is the code at start (`commit`): one entry per (re)start whose commit differs
        commits = meta.get("commits", [])
        self.commits = commits if commits[-1:] == [commit] else commits + [commit]
        if mode == "new" and cfg.imitation != "none":  # the imitated actors are where training starts: keep and log them
            record = self.evaluate(state, 0)
            checkpoint.save(RunDir(run_dir).start, trainer.weights(state),
                            meta={"step": 0, "success_rate": record["eval/success_rate"]})  # fmt: skip
            self.logger.log(0, record)

    def evaluate(self, state, step: int) -> dict:
        """The eval/ records of the acting weights at `step`, kept among the top and as best."""
        trainer, run = self.trainer, RunDir(self.run_dir)
        # on a family, fresh worlds of its training split (never the held-out ones)
        rec = evaluate_weights(jax.random.fold_in(self.key_eval, step), trainer.policy, trainer.weights(state),
                               trainer.env_params, trainer.config.eval_episodes, trainer.config.family())  # fmt: skip
        ev = aggregate(rec, trainer.env_params)
        record = {f"eval/{k}": ev[k] for k in ("success_rate", "reward_mean", "task_time_mean",
                                               "collision_departure_rate") if ev[k] is not None}  # fmt: skip
        keep_top(self.run_dir, trainer.weights(state), step, ev["success_rate"])
        if ev["success_rate"] > self.best:
            self.best = ev["success_rate"]
            checkpoint.save(run.best, trainer.weights(state), meta={"step": step, "success_rate": self.best})
        return record

    def chunk(self, state, metrics: dict, n: int, seconds: float) -> dict:
        """Book a chunk of n steps that took `seconds` and ended in `state`: logs, evaluation, checkpoints."""
        cfg = self.trainer.config
        record = _summary(metrics)
        self.step += n
        if self.step % cfg.eval_every == 0 or self.step == cfg.steps:
            record.update(self.evaluate(state, self.step))
        self.wall += seconds
        record["train/steps_per_s"] = n / seconds
        self.logger.log(self.step, record)
        _save_last(self.run_dir, state, self.step, round(self.wall, 1), self.best, self.commits,
                   finished=self.step == cfg.steps, history=self.history)  # fmt: skip
        return record


def _loop(runs: list[_Run], run, progress: bool, stop_after: int | None) -> list[dict]:
    """Chunks of `run` (one state, or the runs' states stacked when there are several) to the runs' steps."""
    cfg, step = runs[0].trainer.config, runs[0].step
    states = [jax.tree.map(jnp.copy, r.state) for r in runs]  # one buffer per leaf: the loop donates the state
    for r in runs:
        r.state = None  # the start's buffers (a replay among them) are not kept beside the loop's
    state = states[0] if len(runs) == 1 else jax.tree.map(lambda *x: jnp.stack(x), *states)
    del states
    end = cfg.steps if stop_after is None else min(cfg.steps, stop_after)
    bar = _progress(progress, cfg.steps, step)
    while step < end:
        n = min(cfg.eval_every - step % cfg.eval_every, end - step)
        t0 = time.perf_counter()
        state, m = run(state, n)
        jax.block_until_ready(state)
        dt = time.perf_counter() - t0
        step += n
        if len(runs) == 1:
            record = runs[0].chunk(state, m, n, dt)
        else:
            part = lambda tree, i: jax.tree.map(lambda x: x[i], tree)  # noqa: E731
            record = [r.chunk(part(state, i), part(m, i), n, dt) for i, r in enumerate(runs)][0]
        bar(step, record)
    bar(None, None)
    for r in runs:
        r.logger.close()
    return [RunDir(r.run_dir).last_meta() for r in runs]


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
