"""The paper's reported numbers (Tables 3 and 5, as SPEC.md §3 lists them): targets to compare with.

Each entry is (mean, std) or (rate %, None). Keys follow our metric names.
"""

from __future__ import annotations

_T3 = {  # Table 3: algorithm -> evader -> metric -> (value, std)
    "ngasac": {
        "random": {"reward": (50.38, 2.30), "success": (84.8, None), "task_time": (70.39, 6.30), "collision_departure": (1.9, None)},
        "evasive": {"reward": (52.03, 4.93), "success": (77.4, None), "task_time": (95.19, 8.49), "collision_departure": (6.0, None),
                    "search_time": (50.92, 8.58), "disappearance_time": (14.82, 5.39)},
    },
    "masac": {
        "random": {"reward": (47.80, 4.14), "success": (81.5, None), "task_time": (75.91, 5.74), "collision_departure": (4.2, None)},
        "evasive": {"reward": (48.20, 6.88), "success": (71.6, None), "task_time": (109.74, 9.03), "collision_departure": (10.5, None),
                    "search_time": (57.18, 7.99), "disappearance_time": (15.05, 4.40)},
    },
    "mappo": {
        "random": {"reward": (47.22, 3.82), "success": (82.0, None), "task_time": (79.04, 5.05), "collision_departure": (3.1, None)},
        "evasive": {"reward": (47.90, 4.06), "success": (69.5, None), "task_time": (115.37, 8.65), "collision_departure": (9.9, None),
                    "search_time": (67.18, 6.22), "disappearance_time": (14.38, 5.28)},
    },
    "maddpg": {
        "random": {"reward": (47.69, 4.35), "success": (79.1, None), "task_time": (83.38, 4.99), "collision_departure": (5.3, None)},
        "evasive": {"reward": (48.04, 5.63), "success": (69.3, None), "task_time": (121.29, 7.37), "collision_departure": (12.6, None),
                    "search_time": (63.28, 7.83), "disappearance_time": (16.60, 6.35)},
    },
}  # fmt: skip

_T5 = {  # Table 5 (evasive): the ablations
    "ablation1": {"reward": (51.44, None), "success": (74.9, None), "task_time": (104.62, None), "collision_departure": (8.4, None)},
    "ablation2": {"reward": (51.08, None), "success": (74.0, None), "task_time": (100.93, None), "collision_departure": (8.9, None)},
}  # fmt: skip


def reported(algo: str, evader: str) -> dict[str, tuple[float, float | None]]:
    """The paper's S0 numbers for an algorithm and evader ({} where it reports none)."""
    if algo in _T3:
        return dict(_T3[algo].get(evader, {}))
    return dict(_T5.get(algo, {})) if evader == "evasive" else {}
