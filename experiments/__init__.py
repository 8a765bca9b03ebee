"""Research ablations and experiments behind docs/results.md: evaluation tables over several
checkpoints (methods.py), robustness sweeps (robustness.py), paired statistics (paired.py),
per-object tables (table.py), training curves (curves.py), depth and centre errors
(depth_error.py, center_error.py), and the shell scripts that ran the training and evaluation
queues (train_queue.sh, surface_runs.sh, completion_runs.sh, shifted_synth.sh, evaluate_all.sh).

Speed and memory benchmarks are in bench/ (docs/benchmarks.md). Each script runs from the
repository root, e.g. `.venv/bin/python experiments/methods.py --help`; tests:
tests/experiments/test_ablations.py.
"""
