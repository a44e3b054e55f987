"""Learning curves (Figures 8-9): evaluation reward and success rate against environment steps."""

from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def learning_curves(runs: dict[str, list[dict]], path: str | pathlib.Path, title: str = "",
                    reference: dict[str, float] | None = None) -> None:  # fmt: skip
    """Plot eval/reward_mean and eval/success_rate of each named run's metrics records.

    `reference` draws horizontal lines (e.g. {"heuristic": 0.94}) on the success panel.
    """
    fig, (ax_r, ax_s) = plt.subplots(1, 2, figsize=(10, 3.8))
    for name, records in runs.items():
        ev = [r for r in records if r.get("eval/success_rate") is not None]
        steps = [r["step"] for r in ev]
        ax_r.plot(steps, [r["eval/reward_mean"] for r in ev], label=name)
        ax_s.plot(steps, [100 * r["eval/success_rate"] for r in ev], label=name)
    for name, value in (reference or {}).items():
        ax_s.axhline(100 * value, ls="--", lw=1, color="grey")
        ax_s.annotate(name, (0, 100 * value), textcoords="offset points", xytext=(2, 3), fontsize=8, color="grey")
    ax_r.set(xlabel="environment steps", ylabel="evaluation reward (mean)")
    ax_s.set(xlabel="environment steps", ylabel="evaluation success rate (%)", ylim=(0, 100))
    for ax in (ax_r, ax_s):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
