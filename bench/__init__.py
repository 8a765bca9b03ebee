"""Benchmarks of pc_from_image (issue 7): `python -m bench` runs them all and writes
docs/benchmarks.md plus bench/results/latest.json; see bench/__main__.py.

Each benchmark also stays runnable on its own as a script (bench/encoding.py, bench/metrics.py,
bench/train.py, bench/synth.py), and bench/gpu.sh times the `paper` preset on a CUDA machine.
"""
