"""The paper's reported numbers (Tables 3, 4 and 5, as SPEC.md §3 lists them): targets to compare with.

Each entry is (mean, std) or (rate %, None); std is None where the paper gives none. Keys follow
our metric names. tests/experiments/test_paper.py checks every number against SPEC.md's tables.
"""

from __future__ import annotations

METRICS = ("reward", "success", "task_time", "collision_departure", "search_time", "disappearance_time")
_RATES = ("success", "collision_departure")


def _row(*values) -> dict:
    """One column of six metrics: (mean, std) pairs for the times and reward, rates as plain numbers."""
    out = {}
    for name, v in zip(METRICS, values):
        if v is None:
            continue
        out[name] = (float(v), None) if name in _RATES or not isinstance(v, tuple) else (float(v[0]), float(v[1]))
    return out


_T3 = {  # Table 3 (S0): algorithm -> evader -> metric -> (value, std)
    "ngasac": {"random": _row((50.38, 2.30), 84.8, (70.39, 6.30), 1.9, (49.04, 7.36), (8.03, 2.36)),
               "evasive": _row((52.03, 4.93), 77.4, (95.19, 8.49), 6.0, (50.92, 8.58), (14.82, 5.39))},
    "masac": {"random": _row((47.80, 4.14), 81.5, (75.91, 5.74), 4.2, (54.72, 6.70), (7.50, 2.44)),
              "evasive": _row((48.20, 6.88), 71.6, (109.74, 9.03), 10.5, (57.18, 7.99), (15.05, 4.40))},
    "mappo": {"random": _row((47.22, 3.82), 82.0, (79.04, 5.05), 3.1, (55.31, 6.37), (8.91, 2.09)),
              "evasive": _row((47.90, 4.06), 69.5, (115.37, 8.65), 9.9, (67.18, 6.22), (14.38, 5.28))},
    "maddpg": {"random": _row((47.69, 4.35), 79.1, (83.38, 4.99), 5.3, (55.09, 7.60), (10.12, 3.81)),
               "evasive": _row((48.04, 5.63), 69.3, (121.29, 7.37), 12.6, (63.28, 7.83), (16.60, 6.35))},
}  # fmt: skip

_T4 = {  # Table 4: the evasive-trained NGASAC on each scenario (evasive evader; S5 has no reward, search or loss)
    "S0": _row(52.03, 77.4, 95.19, 6, 50.92, 14.82),
    "S1": _row(53.85, 81, 88.40, 7, 49.37, 18.26),
    "S2": _row(48.37, 69, 112.74, 15, 57.06, 30.11),
    "S3": _row(51.82, 75, 101.57, 11, 53.91, 26.5),
    "S4": _row(54.9, 88, 74.60, 9, 41.49, 12.88),
    "S5": _row(None, 90, 92.49, 8, None, None),
}  # fmt: skip

_T5 = {  # Table 5 (S0, evasive): the ablations
    "ngasac": _row(52.03, 77.4, 95.19, 6),
    "ablation1": _row(51.44, 74.9, 104.62, 8.4),
    "ablation2": _row(51.08, 74.0, 100.93, 8.9),
    "masac": _row(48.2, 71.6, 109.74, 10.5),
}  # fmt: skip


def reported(algo: str, evader: str) -> dict[str, tuple[float, float | None]]:
    """The paper's S0 numbers for an algorithm and evader ({} where it reports none).

    Table 3 first (it has the stds); the ablations come from Table 5, which covers the evasive evader only.
    """
    if algo in _T3:
        return dict(_T3[algo].get(evader, {}))
    return dict(_T5.get(algo, {})) if evader == "evasive" else {}


def table3(algo: str, evader: str) -> dict:
    """Table 3's column of an algorithm against an evader ({} if absent)."""
    return dict(_T3.get(algo, {}).get(evader, {}))


def table4(scenario: str) -> dict:
    """Table 4's column of a scenario S0-S5 (the evasive-trained NGASAC; {} if absent)."""
    return dict(_T4.get(scenario, {}))


def table5(algo: str) -> dict:
    """Table 5's column of ngasac, ablation1, ablation2 or masac ({} if absent)."""
    return dict(_T5.get(algo, {}))
