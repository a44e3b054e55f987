"""Seconds to draw one episode's GIF frames: the drawer that `uavsearch render` uses against the earlier way
(a new figure laid out for every frame, one line artist per path segment), interleaved.

    python benchmarks/render_speed.py --policy heuristic --scenario S0 --min-success-s 60 --repeats 3 \
        --out benchmarks/results/render_speed.json

The episode is the first from --seed on that succeeds after at least --min-success-s seconds (as the
figures choose theirs), so that the frame count is that of a typical long episode. Prints the median
seconds of each way and their ratio, with the command, commit and wall-clock (`bench.report.emit`).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import matplotlib.pyplot as plt
import numpy as np

from uavsearch.bench.report import emit, interleaved
from uavsearch.env.render import PHASE_COLOURS, draw_state, figure_to_rgb
from uavsearch.episodes import record_policy
from uavsearch.plotting.trajectories import _history, gif_frames


def earlier_frames(states, params) -> list[np.ndarray]:
    """The baseline: a figure per frame, laid out each time, the paths drawn one segment per artist."""
    positions, phases = _history(states)
    frames = []
    for k in range(len(states)):
        fig, ax = plt.subplots(figsize=(5, 5), dpi=80)
        draw_state(ax, states[k], params)
        for t in range(1, k + 1):
            for i in range(positions.shape[1]):
                ax.plot(positions[t - 1 : t + 1, i, 0], positions[t - 1 : t + 1, i, 1],
                        color=PHASE_COLOURS[int(phases[t])], lw=1.5)  # fmt: skip
        fig.tight_layout()
        frames.append(figure_to_rgb(fig))
        plt.close(fig)
    return frames


def timed(draw) -> float:
    """Seconds of one call."""
    t0 = time.perf_counter()
    draw()
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--policy", default="heuristic")
    ap.add_argument("--scenario", default="S0")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--min-success-s", type=float, default=60.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    ep = record_policy(a.policy, a.scenario, None, a.seed, min_success_s=a.min_success_s)
    states, params = ep["states"], ep["params"]
    samples = interleaved({"earlier": lambda: timed(lambda: earlier_frames(states, params)),
                           "drawer": lambda: timed(lambda: gif_frames(states, params))}, a.repeats)  # fmt: skip
    medians = {k: statistics.median(v) for k, v in samples.items()}
    result = {"policy": a.policy, "scenario": a.scenario, "episode_seed": ep["seed"], "frames": len(states),
              "machine": f"{platform.machine()}, {platform.system()}", "repeats_s": samples,
              "median_s": {k: round(v, 2) for k, v in medians.items()},
              "speedup": round(medians["earlier"] / medians["drawer"], 2)}  # fmt: skip
    emit(result, "benchmarks/render_speed.py", None, t0, False, a.out)


if __name__ == "__main__":
    main()
