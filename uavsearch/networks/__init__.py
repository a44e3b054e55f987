"""Neural network building blocks: MLPs, planar-flow actors, masked multi-head GAT, critics."""
