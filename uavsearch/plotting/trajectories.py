"""Episode figures: the trajectory plot coloured by phase (Figure 12) and an animated GIF."""

from __future__ import annotations

import pathlib

import imageio.v2 as imageio
import jax
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

from uavsearch.atomic import atomic_path
from uavsearch.env.render import PHASE_COLOURS, FrameDrawer, draw_paths, draw_state
from uavsearch.env.state import PHASE_NAMES


def episode_states(s0, traj, length: int) -> list:
    """The initial state and the `length` states of a recorded episode, as a list of pytrees."""
    steps = jax.tree.map(np.asarray, traj.state)  # one transfer, then views
    return [s0] + [jax.tree.map(lambda x: x[t], steps) for t in range(length)]


def _history(states) -> tuple[np.ndarray, np.ndarray]:
    """(positions [t, N, 2], phases [t]) of a list of states."""
    return np.stack([np.asarray(s.pos) for s in states]), np.array([int(s.phase) for s in states])


def draw_trajectory(ax, states, params, title: str = "") -> None:
    """Draw a whole episode's paths by phase from their starts, with the evader's path to its last position."""
    draw_state(ax, states[-1], params, show_grid=False)
    positions, phases = _history(states)
    draw_paths(ax, positions, phases)
    ax.plot(positions[0, :, 0], positions[0, :, 1], ls="none", marker="o", ms=6, mfc="white", mec="black", zorder=3)
    evader = np.stack([np.asarray(s.target_pos) for s in states])  # [t, T, 2]
    for j in range(evader.shape[1]):
        ax.plot(evader[:, j, 0], evader[:, j, 1], color="red", lw=1.0, ls=":")
    handles = [Line2D([0], [0], color=c, lw=2, label=n) for c, n in zip(PHASE_COLOURS, PHASE_NAMES)]
    handles += [Line2D([0], [0], ls="none", marker="o", ms=6, mfc="white", mec="black", label="searcher start"),
                Line2D([0], [0], color="red", ls=":", label="evader"),
                Line2D([0], [0], ls="none", marker="*", ms=10, mfc="red", mec="red", label="evader, last position (white: unfound)")]  # fmt: skip
    ax.legend(handles=handles, loc="upper left", fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)


def trajectory_figure(states, params, path: str | pathlib.Path, title: str = "") -> None:
    """Save the whole episode's paths by phase, with the evader's path, as a PNG."""
    fig, ax = plt.subplots(figsize=(6, 6), dpi=110)
    draw_trajectory(ax, states, params, title)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def gif_frames(states, params, every: int = 1) -> list[np.ndarray]:
    """RGB frames of an episode, one per `every` steps (and the last), each with the paths so far."""
    idx = list(range(0, len(states), every))
    if idx[-1] != len(states) - 1:
        idx.append(len(states) - 1)
    positions, phases = _history(states)
    drawer = FrameDrawer(params)
    try:
        return [drawer(states[k], (positions[: k + 1], phases[: k + 1])) for k in idx]
    finally:
        drawer.close()


def episode_gif(states, params, path: str | pathlib.Path, fps: int = 10, every: int = 1) -> None:
    """Save an animated GIF of an episode, one frame per `every` steps (and the last), `fps` frames a second."""
    # imageio's pillow writer reads `duration` in milliseconds per frame (1 / fps would be a 0 ms delay)
    with atomic_path(path) as tmp:  # written whole: a reader never opens half a GIF
        imageio.mimsave(tmp, gif_frames(states, params, every), format="GIF", duration=1000.0 / fps, loop=0)
