"""Gradient-update latency of NGASAC and MASAC; see uavsearch/bench/update_latency.py."""

from uavsearch.bench.update_latency import main

if __name__ == "__main__":
    main()
