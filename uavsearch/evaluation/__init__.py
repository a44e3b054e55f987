"""One evaluator for every policy: vmapped episodes, per-episode records and aggregates."""
