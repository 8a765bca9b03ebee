"""Seconds per photo through `model.reconstruct` (examples/chair.jpg, batch 1, two threads) for
each checkpoint given: one warm-up call, then the median and minimum of seven. A quick side-by-side
of two releases on one machine; `make bench` holds the project's timed rows.

    python experiments/reconstruct_speed.py runs/old.pt weights/pcfi-cpu-surface-mix50.pt
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

import pc_from_image as pcfi

PHOTO, MASK = "examples/chair.jpg", "examples/masks/chair.png"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("weights", nargs="+", help="checkpoints, in order (repeat one to interleave runs)")
    parser.add_argument("--repeats", type=int, default=7, help="timed calls per checkpoint")
    args = parser.parse_args()
    torch.set_num_threads(2)
    for path in args.weights:
        model = pcfi.load(path, device="cpu")
        model.reconstruct(PHOTO, mask=MASK)
        times = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            model.reconstruct(PHOTO, mask=MASK)
            times.append(time.perf_counter() - start)
        print(f"{path}: median {statistics.median(times):.3f} s, min {min(times):.3f} s per photo")


if __name__ == "__main__":
    main()
