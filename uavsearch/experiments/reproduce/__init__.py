"""`uavsearch reproduce`: the paper's tables from a plan of training cells (plan.py), each trained and
evaluated into a raw record (cells.py), the tables made from those records (tables.py, stats.py)."""
