"""`pcfi evaluate`: checkpoints measured on a data set split, in the layout of the paper's tables.

``evaluation.evaluate.evaluate`` runs the networks and measures every view (per_view), aggregate
makes the per-category and overall means, tables scales and lays them out, outputs writes and
prints them; docs/evaluation.md has the protocol. This package module imports nothing heavy.
"""
