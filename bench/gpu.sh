#!/usr/bin/env bash
# CUDA benchmark of the paper preset (issue 7): forward latency at batch 1 (vs the paper's 51 ms),
# throughput at batch 16, training samples/s per stage (AMP off / on for joint), peak GPU memory.
# Prints a table; writes $OUT/gpu.json when OUT is set. Under 8 minutes (budget per part, deadline).
# Uses the repository's .venv as carried (nothing is installed); PYTHON=/path/to/python overrides.
# Exit code 2 with a one-line reason when no CUDA device (or a CPU-only torch) is found.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
PY="${PYTHON:-.venv/bin/python}"
if ! command -v "$PY" >/dev/null 2>&1; then
    echo "bench/gpu.sh: no python at $PY; carry the repository's .venv or set PYTHON=/path/to/python" >&2
    exit 2
fi
# The script stops starting parts after 400 s; the hard limit only guards against a hang.
exec timeout --signal=INT --kill-after=10 470 "$PY" -m bench.gpu "$@"
