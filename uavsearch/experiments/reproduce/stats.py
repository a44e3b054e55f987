"""Figures across seeds, by rliable's conventions (Agarwal et al. 2021), through rliable's bootstrap.

Each seed's figure is one run's evaluation (one task, so the stratified bootstrap resamples runs).
The interquartile mean trims a quarter at each end (scipy's trim_mean, as rliable), so with fewer
than four seeds it is the plain mean; its interval is the percentile interval of `REPS` bootstrap
resamples from a fixed random state, so a table is the same every time it is made. rliable's
bootstraps draw their resamples from numpy's global generator whatever `random_state` they are
given (`StratifiedBootstrap.update_indices` calls `np.random.choice`), so each interval seeds that
generator for its own call and gives the caller's state back afterwards.

The bootstraps call the statistic REPS times per interval, and scipy's per-call argument handling made
that most of a table's time (80% of writing results/paper's tables). `iqm` and `improvement` are rliable's
`aggregate_iqm` and `probability_of_improvement` for one task without it: the same partition and mean,
the Mann-Whitney U as its count of wins and half ties; the same bits (tests/experiments/test_reproduce.py).
"""

from __future__ import annotations

import warnings

import numpy as np

REPS = 2_000
CONFIDENCE = 0.95


def _interval(scores: dict, func) -> tuple[float, float, float]:
    """(point, CI low, high) of func over one entry's stratified bootstrap (rliable, fixed random state)."""
    from rliable import library

    caller = np.random.get_state()
    np.random.seed(0)  # the resamples rliable draws from the global generator (module docstring)
    try:
        with warnings.catch_warnings():  # arch's notice that rliable hands it a RandomState
            warnings.filterwarnings("ignore", "random_state is deprecated", FutureWarning)
            point, ci = library.get_interval_estimates(scores, lambda *s: np.array([func(*s)]), reps=REPS,
                                                       confidence_interval_size=CONFIDENCE,
                                                       random_state=np.random.RandomState(0))  # fmt: skip
    finally:
        np.random.set_state(caller)
    (name,) = scores
    return float(point[name][0]), float(ci[name][0, 0]), float(ci[name][1, 0])


def mean_sd(values) -> tuple[float, float | None]:
    """Mean and sample standard deviation (None for one value)."""
    v = np.asarray(values, float)
    return float(v.mean()), (float(v.std(ddof=1)) if v.size > 1 else None)


def iqm(scores: np.ndarray) -> float:
    """The mean of the scores left after a quarter is cut from each end (rliable's `aggregate_iqm`:
    scipy's `trim_mean(scores, 0.25, axis=None)`, the same partition and mean)."""
    a = np.asarray(scores, float).ravel()
    low = int(0.25 * a.size)
    return np.mean(np.partition(a, (low, a.size - low - 1))[low : a.size - low])


def improvement(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) of one task's runs [runs, 1] (rliable's `probability_of_improvement`: the Mann-Whitney U of X
    over Y, the pairs X wins and half the ties, over all pairs; identical runs 0.5, as the count gives too)."""
    x, y = np.asarray(x, float)[:, 0], np.asarray(y, float)[:, 0]
    wins = np.sum(x[:, None] > y[None, :]) + 0.5 * np.sum(x[:, None] == y[None, :])
    return wins / (x.size * y.size)


def iqm_ci(values) -> tuple[float, float, float]:
    """(IQM, 95% CI low, high) over runs."""
    return _interval({"x": np.asarray(values, float).reshape(-1, 1)}, iqm)


def probability_of_improvement(x, y) -> tuple[float, float, float]:
    """(P(X > Y), 95% CI low, high): the chance that a run of X beats a run of Y (ties count half)."""
    pair = (np.asarray(x, float).reshape(-1, 1), np.asarray(y, float).reshape(-1, 1))
    return _interval({"xy": pair}, improvement)
