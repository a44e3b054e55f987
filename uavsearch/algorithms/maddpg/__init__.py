"""MADDPG (Lowe et al. 2017): deterministic actors with a centralised critic, the paper's baseline."""
