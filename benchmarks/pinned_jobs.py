"""Pinned trainings side by side against one on every core; see uavsearch/bench/pinned_jobs.py.

    python benchmarks/pinned_jobs.py --out benchmarks/results/pinned_jobs.json
"""

from uavsearch.bench.pinned_jobs import main

if __name__ == "__main__":
    main()
