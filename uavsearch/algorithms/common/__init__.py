"""Pieces every trainer shares: replay, input normalisation, schedules, checkpoints, logging, the run loop."""
