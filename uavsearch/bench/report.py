"""How every benchmark repeats and reports: interleaved repeats, and provenance added to its JSON,
printed, optionally written to a file."""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable

from uavsearch.provenance import git_commit


def interleaved(timers: dict[str, Callable[[], float]], repeats: int) -> dict[str, list[float]]:
    """Every timer once per round, in order, for `repeats` rounds: a slow stretch of the machine
    then falls on all the figures alike instead of on whichever was being measured."""
    samples: dict[str, list[float]] = {k: [] for k in timers}
    for _ in range(repeats):
        for k, timer in timers.items():
            samples[k].append(timer())
    return samples


def run_loop_timer(trainer, steps: int, warm: tuple[int, ...] | None = None) -> Callable[[], float]:
    """A timer of a trainer's run loop, jitted as `uavsearch train` runs it (`trainer.jit_run`, the state donated):
    environment steps per second of one call of `steps`, each call going on from the state the last one left.
    The untimed calls of `warm` (step counts; one of `steps` when None) run first, from the seed-0 state."""
    import jax
    import jax.numpy as jnp

    from uavsearch.algorithms.common.trainer import jit_run

    run = jit_run(trainer, donate=True)
    box = [jax.tree.map(jnp.copy, trainer.init(jax.random.PRNGKey(0)))]
    for n in (steps,) if warm is None else warm:
        box[0] = jax.block_until_ready(run(box[0], n)[0])

    def rate() -> float:
        t0 = time.perf_counter()
        box[0] = jax.block_until_ready(run(box[0], steps)[0])
        return steps / (time.perf_counter() - t0)

    return rate


def emit(result: dict, module: str, argv: list[str] | None, t0: float, as_json: bool, out: str | None) -> None:
    """Add command, commit and wall-clock to `result`, print it, and write it to `out` if given."""
    if argv is None:  # the command line as typed, interpreter shown as `python`
        result["command"] = " ".join(["python", *sys.orig_argv[1:]])
    else:
        result["command"] = " ".join([f"python -m {module}", *argv])
    result["commit"] = git_commit()
    result["wall_clock_s"] = round(time.perf_counter() - t0, 1)
    print(json.dumps(result, indent=None if as_json else 2))
    if out:
        with open(out, "w") as f:
            f.write(json.dumps(result, indent=2) + "\n")
