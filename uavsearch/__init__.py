"""uavsearch: multi-UAV cooperative search in JAX (environment, evaluation, NGASAC and baselines)."""

__version__ = "0.1.0"
