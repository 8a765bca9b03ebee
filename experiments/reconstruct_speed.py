"""Seconds per photo through `model.reconstruct` (examples/chair.jpg, batch 1, two threads) for
each checkpoint given, timed in a rotating order by bench.timing.interleaved_ms so that all see the
same machine load: one warm-up call each, then the median of ``--repeats``. A quick side-by-side
of two releases on one machine; `make bench` holds the project's timed rows.

    python experiments/reconstruct_speed.py runs/old.pt weights/pcfi-cpu-surface-mix50.pt
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from bench.machine import REPO  # noqa: E402
from bench.timing import interleaved_ms  # noqa: E402

PHOTO, MASK = REPO / "examples" / "chair.jpg", REPO / "examples" / "masks" / "chair.png"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("weights", nargs="+", help="checkpoints to compare")
    parser.add_argument("--repeats", type=int, default=14, help="timed calls per checkpoint")
    args = parser.parse_args()
    import torch

    import pc_from_image as pcfi

    torch.set_num_threads(2)
    models = {path: pcfi.load(path, device="cpu") for path in args.weights}
    fns = {path: (lambda m=model: m.reconstruct(PHOTO, mask=MASK)) for path, model in models.items()}
    medians, rows = interleaved_ms(fns, args.repeats)
    for path, ms in medians.items():
        print(f"{path}: median {ms / 1e3:.3f} s, min {min(r[path] for r in rows) / 1e3:.3f} s per photo ({args.repeats} calls)")


if __name__ == "__main__":
    main()
