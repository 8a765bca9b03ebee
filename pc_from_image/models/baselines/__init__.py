"""Baselines that share the data, losses and budget of the main model: PSGN-style and PCN-style."""
