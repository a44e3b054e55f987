"""Figures 8-14 from the plan's raw records (and, for the trajectories, the policies they chose), PNG and PDF.

- 8, 9: evaluation reward and success during training, per algorithm and evader: the mean over seeds,
  with the band from the lowest to the highest seed at each step.
- 10: reward, success, task time and collision/departure of each algorithm per evader (ours: mean ±
  sd over seeds; the paper's beside, dashed).
- 11: task, search and disappearance time bars per evader (the paper's as black marks).
- 12: one episode's trajectories by phase per evader, and its GIF.
- 13: the same on S1-S5, the generalization environments (the evasive-trained policy).
- 14: Table 5's four metrics as bars (the paper's as black marks).

Trajectories show NGASAC's seed-0 chosen checkpoint (the first algorithm of the plan when it has no
NGASAC), its copy under out/checkpoints/ where there is one, on evaluation episode `EPISODE_SEED`,
whatever its outcome, which each title states.
`figures.json` names the source of every file; `inputs.json` holds a digest of what each figure was drawn
from (its records, or its chosen checkpoints' files, and the code that draws it), and a figure whose files
are there with the same digest is not drawn again: the same inputs draw the same bytes (tested), so a
rerun of `reproduce` that trained and evaluated nothing new spends no time on its figures.
"""

from __future__ import annotations

import functools
import hashlib
import json
import pathlib
import sys
import textwrap
from importlib import metadata

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from uavsearch.atomic import atomic_path, write_atomic  # noqa: E402
from uavsearch.experiments import paper  # noqa: E402
from uavsearch.experiments.reproduce import stats  # noqa: E402
from uavsearch.experiments.reproduce.cells import kept_checkpoint  # noqa: E402
from uavsearch.experiments.reproduce.plan import EVADERS, MIXED, TABLE3_ALGOS, TABLE4_SCENARIOS, TABLE5_ALGOS  # noqa: E402
from uavsearch.experiments.reproduce.tables import seed_records  # noqa: E402

EPISODE_SEED = 0
# (our key, the paper's name, axis label, scale)
METRICS = [("reward_mean", "reward", "reward", 1.0), ("success_rate", "success", "success %", 100.0),
           ("task_time_mean", "task_time", "task time s", 1.0),
           ("collision_departure_rate", "collision_departure", "collision/departure %", 100.0)]  # fmt: skip
TIMES = [("task_time_mean", "task_time", "task"), ("search_time_mean", "search_time", "search"),
         ("disappearance_time_mean", "disappearance_time", "disappearance")]  # fmt: skip
FIGURES = {"table3": ("fig8", "fig9", "fig10", "fig11", "fig12"), "table4": ("fig13",), "table5": ("fig14",)}


def _save(fig, out: pathlib.Path, name: str) -> list[str]:
    """Save a figure as <name>.png and <name>.pdf under out; returns the paths. The PDF carries no
    creation date, so a refresh that draws the same figure writes the same bytes."""
    fig.tight_layout()
    paths = [out / f"{name}.{ext}" for ext in ("png", "pdf")]
    for p in paths:
        with atomic_path(p) as tmp:
            fig.savefig(tmp, format=p.suffix[1:], dpi=120, metadata={"CreationDate": None} if p.suffix == ".pdf" else None)
    plt.close(fig)
    return [str(p) for p in paths]


def curve_band(records: list[dict], key: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(steps, mean, lowest, highest) over seeds of a curve key, on the steps every seed evaluated."""
    per_seed = [{c["step"]: c[key] for c in r["curve"] if key in c} for r in records]
    steps = sorted(set.intersection(*(set(s) for s in per_seed)))
    values = np.array([[s[t] for t in steps] for s in per_seed], dtype=float)
    return np.array(steps), values.mean(0), values.min(0), values.max(0)


def _by_evader(raw: pathlib.Path, algos: tuple[str, ...], evaders=EVADERS) -> dict[str, dict[str, list[dict]]]:
    """{evader: {algo: seed records}} of the algorithms that have records."""
    out = {}
    for e in evaders:
        found = {a: r for a in algos if (r := seed_records(raw, a, e))}
        if found:
            out[e] = found
    return out


def learning_curves(groups: dict, out: pathlib.Path, name: str, key: str, label: str, scale: float) -> list[str]:
    """Figure 8 (reward) or 9 (success): one panel per evader, a mean line and a seed band per algorithm."""
    fig, axes = plt.subplots(1, len(groups), figsize=(5.5 * len(groups), 3.8), squeeze=False)
    for ax, (evader, algos) in zip(axes[0], groups.items()):
        for algo, records in algos.items():
            steps, mean, lo, hi = curve_band(records, key)
            ax.plot(steps, scale * mean, label=f"{algo} ({len(records)} seed{'s' if len(records) != 1 else ''})")
            ax.fill_between(steps, scale * lo, scale * hi, alpha=0.2)
        ax.set(title=f"{evader} evader", xlabel="environment steps", ylabel=label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, out, name)


def _ours(records: list[dict], key: str) -> tuple[float, float]:
    """(mean, sd) over seeds of a result key (sd 0 for one seed), as the tables compute them."""
    mean, sd = stats.mean_sd([r["results"][key] for r in records])
    return mean, sd or 0.0


def metric_lines(groups: dict, out: pathlib.Path) -> list[str]:
    """Figure 10: per evader (rows), each metric (columns) across the algorithms, ours beside the paper's."""
    fig, axes = plt.subplots(len(groups), len(METRICS), figsize=(3.6 * len(METRICS), 3.2 * len(groups)), squeeze=False)
    for row, (evader, algos) in zip(axes, groups.items()):
        names = list(algos)
        x = np.arange(len(names))
        for ax, (key, paper_name, label, scale) in zip(row, METRICS):
            ours = np.array([_ours(algos[a], key) for a in names])
            ax.errorbar(x, scale * ours[:, 0], yerr=scale * ours[:, 1], marker="o", capsize=3, label="ours")
            ref = [paper.table3(a, evader).get(paper_name, (np.nan,))[0] for a in names]
            ax.plot(x, ref, marker="s", ls="--", color="grey", label="paper")
            ax.set_xticks(x, names, fontsize=8)
            ax.set(title=f"{label}, {evader}")
            ax.grid(alpha=0.3)
        row[0].legend(fontsize=8)
    return _save(fig, out, "fig10")


def _bars(ax, names: list[str], groups: list[tuple[str, list, list]], ylabel: str) -> None:
    """Grouped bars: for each (group label, our (mean, sd) per name, the paper's value per name)."""
    width = 0.8 / len(names)
    for i, name in enumerate(names):
        xs = np.arange(len(groups)) + (i - (len(names) - 1) / 2) * width
        means = [g[1][i][0] for g in groups]
        sds = [g[1][i][1] for g in groups]
        ax.bar(xs, means, width, yerr=sds, capsize=2, label=name)
        ax.plot(xs, [g[2][i] for g in groups], "k_", ms=10, mew=2)
    ax.plot([], [], "k_", ms=10, mew=2, label="paper")
    ax.set_xticks(np.arange(len(groups)), [g[0] for g in groups])
    ax.set(ylabel=ylabel)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)


def time_bars(groups: dict, out: pathlib.Path) -> list[str]:
    """Figure 11: task, search and disappearance time per algorithm, one panel per evader."""
    fig, axes = plt.subplots(1, len(groups), figsize=(5.5 * len(groups), 3.8), squeeze=False)
    for ax, (evader, algos) in zip(axes[0], groups.items()):
        names = list(algos)
        bars = [(label, [_ours(algos[a], key) for a in names],
                 [paper.table3(a, evader).get(p, (np.nan,))[0] for a in names]) for key, p, label in TIMES]  # fmt: skip
        _bars(ax, names, bars, "seconds")
        ax.set_title(f"{evader} evader")
    return _save(fig, out, "fig11")


def ablation_bars(algos: dict[str, list[dict]], out: pathlib.Path) -> list[str]:
    """Figure 14: Table 5's four metrics, one panel each (they have different units)."""
    names = list(algos)
    x = np.arange(len(names))
    fig, axes = plt.subplots(1, len(METRICS), figsize=(3.6 * len(METRICS), 3.6))
    for ax, (key, p, label, scale) in zip(axes, METRICS):
        ours = np.array([_ours(algos[a], key) for a in names])
        ax.bar(x, scale * ours[:, 0], 0.6, yerr=scale * ours[:, 1], capsize=3, color=[f"C{i}" for i in x])
        ax.plot(x, [paper.table5(a).get(p, (np.nan,))[0] for a in names], "k_", ms=14, mew=2, label="paper")
        ax.set_xticks(x, names, fontsize=8)
        ax.set(title=label)
        ax.grid(alpha=0.3, axis="y")
    axes[0].legend(fontsize=8)
    return _save(fig, out, "fig14")


def _trajectory_policy(raw: pathlib.Path, evader: str, algos=TABLE3_ALGOS,
                       critic: str = "joint") -> tuple[str, str, float] | None:  # fmt: skip
    """(algo, chosen checkpoint, its mean task time in s) of seed 0 of NGASAC, else of the first of `algos`
    with a seed-0 record (`evader` MIXED: the family-trained cells' with `critic`). The checkpoint is its copy
    kept beside the raw records where there is one (`cells.keep_checkpoint`), so a clean clone draws the same
    figure."""
    for algo in algos:
        records = seed_records(raw, algo, evader, critic=critic)
        if records and records[0]["identity"]["cell"]["seed"] == 0:
            kept = kept_checkpoint(raw.parent, records[0])
            chosen = str(kept) if kept.is_dir() else records[0]["selection"]["chosen"]
            return algo, chosen, records[0]["results"]["task_time_mean"]
    return None


def _here(policy: str, figure: str) -> bool:
    """Whether a chosen checkpoint's run directory is on this machine; if not, says on stderr that
    `figure` keeps its earlier files (a fresh clone has the raw records, not the runs)."""
    if pathlib.Path(policy.partition(":")[0]).is_dir():
        return True
    print(f"{figure}: {policy} is not on this machine; its earlier files (if any) are kept", file=sys.stderr)
    return False


def trajectories(panels: list[tuple], out: pathlib.Path, name: str, cols: int) -> tuple[list, list[dict]]:
    """Trajectory panels, each (policy, scenario, evader, min_success_s): the first episode from seed
    EPISODE_SEED on that succeeds after at least min_success_s (None: EPISODE_SEED's own; see
    `episodes.record_policy`); returns the paths and the episodes."""
    from uavsearch.episodes import record_policy
    from uavsearch.plotting.trajectories import draw_trajectory

    rows = -(-len(panels) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 5 * rows), squeeze=False)
    episodes = []
    for ax, (policy, scenario, evader, min_success_s) in zip(axes.flat, panels):
        ep = record_policy(policy, scenario, evader, EPISODE_SEED, min_success_s)
        draw_trajectory(ax, ep["states"], ep["params"], "\n".join(textwrap.wrap(ep["title"], 56)))
        episodes.append(ep)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    return _save(fig, out, name), episodes


@functools.lru_cache(maxsize=1)
def _code() -> str:
    """What draws a figure besides its inputs: the package's code and libraries (`stored.fingerprint`, which
    names the CPU, as an episode's rounding does) and the versions of the libraries that plot and encode
    (fixed for a process, as the fingerprint is)."""
    from uavsearch import stored

    versions = [f"{name}={metadata.version(name)}" for name in ("matplotlib", "imageio", "pillow")]
    return ";".join([stored.fingerprint(), *versions])


def _digest(*parts) -> str:
    """SHA-256 of JSON-able parts and the drawing code (`_code`)."""
    return hashlib.sha256(json.dumps([_code(), *parts], sort_keys=True, default=str).encode()).hexdigest()


def _checkpoint_files(policy: str) -> list[str]:
    """A run checkpoint's files and its run's config as "path:sha256", in path order (`rundir.checkpoint_digests`):
    what an episode of it depends on."""
    from uavsearch.algorithms.common.rundir import PolicySpec, checkpoint_digests

    spec = PolicySpec.parse(policy)
    return [f"{k}:{v}" for k, v in sorted(checkpoint_digests(spec.run.config, spec.run.checkpoint(spec.checkpoint)).items())]


def write_figures(raw: pathlib.Path, out: pathlib.Path, which: list[str], episodes: bool = True) -> dict:
    """Write the figures of each table in `which` under out/figures from whatever raw records exist; returns
    {file: its source} of those figures, also written to figures.json. A figure whose files are there, drawn
    from the same inputs (`inputs.json`), is kept as it is. `episodes=False` leaves out the trajectory figures
    and GIFs, the only ones that need the chosen checkpoints (kept under out/checkpoints/, else the run
    directories) beside the raw records."""
    from uavsearch.plotting.trajectories import episode_gif

    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    index, inputs_path = fig_dir / "figures.json", fig_dir / "inputs.json"
    before = json.loads(index.read_text()) if index.exists() else {}
    inputs = json.loads(inputs_path.read_text()) if inputs_path.exists() else {}
    sources: dict[str, str] = {}

    def draw(name: str, files: list[str], key: str, make) -> None:
        """make() -> {file: source} draws figure `name` (its files), unless they are there from inputs `key`."""
        if inputs.get(name) == key and all(f in before and (fig_dir / f).exists() for f in files):
            sources.update({f: before[f] for f in files})
            return
        sources.update(make())
        inputs[name] = key

    def named(paths, source) -> dict:
        return {pathlib.Path(p).name: source for p in paths}

    def both(name: str) -> list[str]:
        return [f"{name}.png", f"{name}.pdf"]

    groups = _by_evader(raw, TABLE3_ALGOS)
    if "table3" in which and groups:
        for name, key, label, scale in (("fig8", "eval/reward_mean", "evaluation reward (mean)", 1.0),
                                        ("fig9", "eval/success_rate", "evaluation success %", 100.0)):  # fmt: skip
            draw(name, both(name), _digest(name, groups),
                 lambda n=name, k=key, lb=label, sc=scale: named(learning_curves(groups, fig_dir, n, k, lb, sc), "raw/*.json curves"))
        draw("fig10", both("fig10"), _digest("fig10", groups), lambda: named(metric_lines(groups, fig_dir), "raw/*.json results"))
        draw("fig11", both("fig11"), _digest("fig11", groups), lambda: named(time_bars(groups, fig_dir), "raw/*.json results"))
    # Figure 12 and the GIFs: a typical success, the first one at least as long as the policy's mean task time
    panels = [(p[1], "S0", e, p[2]) for e in groups if (p := _trajectory_policy(raw, e))]
    if "table3" in which and episodes and panels and all(_here(p[0], "fig12 and the GIFs") for p in panels):

        def fig12() -> dict:
            paths, recorded = trajectories(panels, fig_dir, "fig12", len(panels))
            shown = zip(panels, recorded)
            drawn = named(paths, "; ".join(f"{p[0]} on S0 ({p[2]}), episode seed {e['seed']}" for p, e in shown))
            for (policy, _, evader, _), ep in zip(panels, recorded):
                gif = fig_dir / f"episode_{evader}.gif"
                episode_gif(ep["states"], ep["params"], gif, every=2)
                drawn.update(named([gif], f"{policy} on S0 ({evader}), episode seed {ep['seed']}: {ep['outcome']}"))
            return drawn

        files = [*both("fig12"), *(f"episode_{p[2]}.gif" for p in panels)]
        draw("fig12", files, _digest("fig12", panels, [_checkpoint_files(p[0]) for p in panels]), fig12)
    # Figure 13: a family-trained policy where one has records (it never trained on S1-S5; the set critic's
    # first, the better of the two on the family's training worlds), else the S0-trained
    p = None
    if "table4" in which and episodes:
        family = (_trajectory_policy(raw, MIXED, ("ngasac",), critic) for critic in ("set", "joint"))
        p = next((f for f in family if f), None) or _trajectory_policy(raw, "evasive")
    if p and _here(p[1], "fig13"):
        panels13 = [(p[1], s, "evasive", None) for s in TABLE4_SCENARIOS[1:]]
        draw("fig13", both("fig13"), _digest("fig13", panels13, _checkpoint_files(p[1])),
             lambda: named(trajectories(panels13, fig_dir, "fig13", 3)[0], f"{p[1]} on S1-S5 (evasive), episode seed {EPISODE_SEED}"))
    ablations = {a: r for a in TABLE5_ALGOS if (r := seed_records(raw, a, "evasive"))}
    if "table5" in which and ablations:
        draw("fig14", both("fig14"), _digest("fig14", ablations), lambda: named(ablation_bars(ablations, fig_dir), "raw/*.json results"))
    # every figure written so far, by this table's call or an earlier one's
    write_atomic(index, json.dumps(dict(sorted({**before, **sources}.items())), indent=2) + "\n")
    write_atomic(inputs_path, json.dumps(dict(sorted(inputs.items())), indent=2) + "\n")
    return sources
