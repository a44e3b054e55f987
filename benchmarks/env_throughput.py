"""Environment throughput benchmark (same as `uavsearch bench env`); see uavsearch/bench/env_throughput.py.

    python benchmarks/env_throughput.py --out benchmarks/results/env_throughput.json
"""

from uavsearch.bench.env_throughput import main

if __name__ == "__main__":
    main()
