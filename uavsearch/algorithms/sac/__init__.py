"""Centralised soft actor-critic for the team: NGASAC, its two ablations and MASAC (one trainer, two switches)."""
