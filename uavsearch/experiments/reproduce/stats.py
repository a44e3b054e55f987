"""Figures across seeds, by rliable's conventions (Agarwal et al. 2021), through rliable itself.

Each seed's figure is one run's evaluation (one task, so the stratified bootstrap resamples runs).
The interquartile mean trims a quarter at each end (scipy's trim_mean, as rliable), so with fewer
than four seeds it is the plain mean; its interval is the percentile interval of `REPS` bootstrap
resamples from a fixed random state, so a table is the same every time it is made. rliable's
bootstraps draw their resamples from numpy's global generator whatever `random_state` they are
given (`StratifiedBootstrap.update_indices` calls `np.random.choice`), so each interval seeds that
generator for its own call and gives the caller's state back afterwards.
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


def iqm_ci(values) -> tuple[float, float, float]:
    """(IQM, 95% CI low, high) over runs."""
    from rliable import metrics

    return _interval({"x": np.asarray(values, float).reshape(-1, 1)}, metrics.aggregate_iqm)


def probability_of_improvement(x, y) -> tuple[float, float, float]:
    """(P(X > Y), 95% CI low, high): the chance that a run of X beats a run of Y (ties count half)."""
    from rliable import metrics

    pair = (np.asarray(x, float).reshape(-1, 1), np.asarray(y, float).reshape(-1, 1))
    return _interval({"xy": pair}, metrics.probability_of_improvement)
