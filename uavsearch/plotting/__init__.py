"""Figures: learning curves, trajectories by phase (Figure 12), animations."""
