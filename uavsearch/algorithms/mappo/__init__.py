"""MAPPO (Yu et al. 2022): PPO with per-searcher actors and a centralised value, the paper's baseline."""
