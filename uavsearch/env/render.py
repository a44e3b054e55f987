"""Draw a state as an RGB frame: explored grid, obstacles, sensing discs, searchers, evader,
the suspected disc while focused, and trajectories coloured by phase (the paper's Figure 12)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402

from uavsearch.env import grid  # noqa: E402
from uavsearch.env.phases import disc_radius, task_of  # noqa: E402
from uavsearch.env.state import FOCUSED, PHASE_NAMES  # noqa: E402

PHASE_COLOURS = ("tab:blue", "tab:green", "gold")  # search, track, focused


def draw_state(ax, state, params, history=None, show_grid: bool = True) -> None:
    """Draw one (unbatched) state on a matplotlib axis; history = (positions [t, N, 2], phases [t])."""
    size = params.size
    ax.set_xlim(0, size)
    ax.set_ylim(0, size)
    ax.set_aspect("equal")
    if show_grid:
        explored = np.asarray(grid.unpack(np.asarray(state.explored), params.grid_cells))
        ax.imshow(explored, origin="lower", extent=(0, size, 0, size), cmap="Greys", vmin=0, vmax=4, alpha=0.6)
    for r in np.asarray(state.obstacles):
        ax.add_patch(Rectangle((r[0], r[1]), r[2] - r[0], r[3] - r[1], color="dimgray"))
    pos = np.asarray(state.pos)
    for p in pos:
        ax.add_patch(Circle(p, params.sensing_radius, fill=False, ls="--", lw=0.6, color="tab:blue"))
    if int(state.phase) == FOCUSED:
        radius = float(disc_radius(int(state.lost_steps), params))
        ax.add_patch(Circle(np.asarray(state.last_known), radius, color="gold", alpha=0.25))
    if history is not None:
        draw_paths(ax, *history)
    h = np.asarray(state.heading)
    ax.quiver(pos[:, 0], pos[:, 1], np.cos(h), np.sin(h), color="black", scale=25, width=0.006)
    marked = np.asarray(task_of(params).marked(state))
    for i, t in enumerate(np.asarray(state.target_pos)):
        ax.plot(*t, marker="*", ms=12, color="red" if marked[i] else "white", mec="red")
    ax.set_title(f"t = {int(state.t) * params.dt:.0f} s   phase: {PHASE_NAMES[int(state.phase)]}", fontsize=9)


def draw_paths(ax, positions: np.ndarray, phases: np.ndarray) -> None:
    """Searcher paths [t, N, 2] with each segment coloured by the phase [t] at its end (one artist for all)."""
    if len(positions) < 2:
        return
    segments = np.stack([positions[:-1], positions[1:]], axis=2)  # [t-1, N, 2 ends, 2]
    colours = np.repeat(np.asarray(PHASE_COLOURS, dtype=object)[phases[1:].astype(int)], positions.shape[1])
    ax.add_collection(LineCollection(segments.reshape(-1, 2, 2), colors=list(colours), linewidths=1.5))


def figure_to_rgb(fig) -> np.ndarray:
    """Rasterise a matplotlib figure into a uint8 [H, W, 3] array."""
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


class FrameDrawer:
    """RGB frames of states on one figure whose layout is computed once: each frame clears the axis and draws
    the state anew, where a figure per frame would lay out (tight_layout) and allocate every time."""

    def __init__(self, params, dpi: int = 80):
        """A 5 x 5 inch figure at `dpi`, laid out for the parameters' area."""
        self.params = params
        self.fig, self.ax = plt.subplots(figsize=(5, 5), dpi=dpi)
        self._layout = False

    def __call__(self, state, history=None) -> np.ndarray:
        """The frame (uint8 [H, W, 3]) of one (unbatched) state; history = (positions [t, N, 2], phases [t])."""
        self.ax.clear()
        draw_state(self.ax, state, self.params, history)
        if not self._layout:  # every frame has the same axis, ticks and title size: lay out once
            self.fig.tight_layout()
            self._layout = True
        return figure_to_rgb(self.fig)

    def close(self) -> None:
        """Release the figure."""
        plt.close(self.fig)


def render_frame(state, params, history=None, dpi: int = 80) -> np.ndarray:
    """An RGB frame (uint8 [H, W, 3]) of one state."""
    drawer = FrameDrawer(params, dpi)
    try:
        return drawer(state, history)
    finally:
        drawer.close()
