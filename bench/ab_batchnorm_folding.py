"""A/B at batch 16 on the shipped weights: channels-last only (the earlier for_inference) against
for_inference() with every BatchNorm folded into its conv; interleaved, median of 5.

    .venv/bin/python bench/ab_batchnorm_folding.py THREADS
"""

from __future__ import annotations

import copy
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import torch  # noqa: E402

from bench.forward import example_batch  # noqa: E402
from pc_from_image.inference.weights import SHIPPED_WEIGHTS  # noqa: E402
from pc_from_image.metrics.chamfer import chamfer_distance  # noqa: E402
from pc_from_image.training.checkpoint import load_model  # noqa: E402


def main() -> None:
    torch.set_num_threads(int(sys.argv[1]) if len(sys.argv) > 1 else 1)
    plain, _ = load_model(REPO / SHIPPED_WEIGHTS)
    folded = copy.deepcopy(plain).for_inference()
    plain.eval()
    plain.depth_net.to(memory_format=torch.channels_last)
    image, mask, K, _ = example_batch(plain.config, 16)
    t_plain, t_folded = [], []
    with torch.inference_mode():
        a, b = plain(image, mask, K), folded(image, mask, K)
        cd = chamfer_distance(a["points"], b["points"])
        for _ in range(5):
            t = time.perf_counter()
            plain(image, mask, K)
            t_plain.append(time.perf_counter() - t)
            t = time.perf_counter()
            folded(image, mask, K)
            t_folded.append(time.perf_counter() - t)
    print(f"batch 16: channels-last {statistics.median(t_plain) * 1e3:.0f} ms, + BatchNorm folded {statistics.median(t_folded) * 1e3:.0f} ms; "
          f"largest CD x1000 between the two outputs {1000 * float(cd.max()):.4f}")


if __name__ == "__main__":
    main()
