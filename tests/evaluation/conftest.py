"""Session fixtures: the tiny data set, one checkpoint per model kind, one shared evaluation run."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from evaluation_helpers import make_eval_checkpoint, make_eval_data  # noqa: E402

FAST = {"gt_points": 2048, "emd_points": 256, "workers": 2}
"""2048 GT points instead of all 16384 and EMD on 256 points instead of 1024: the tiny network's 64
points resampled to 1024 make a degenerate assignment problem (0.5 s a view); the code path is the same."""


@pytest.fixture(scope="session")
def eval_data(tmp_path_factory) -> Path:
    return make_eval_data(tmp_path_factory.mktemp("evaldata") / "synth")


@pytest.fixture(scope="session")
def weights(tmp_path_factory) -> dict[str, Path]:
    """stage -> checkpoint: joint (grid pipeline), pcn (PCN completion), psgn, depth."""
    root = tmp_path_factory.mktemp("weights")
    return {stage: make_eval_checkpoint(root / stage / "best.pt", stage, seed=i) for i, stage in enumerate(("joint", "pcn", "psgn", "depth"))}


@pytest.fixture(scope="session")
def fast_options() -> dict:
    return dict(FAST)


@pytest.fixture(scope="session")
def evaluated(eval_data, weights):
    """One evaluation of all four checkpoints on every test view (shared by the read-only tests)."""
    from pc_from_image.evaluation.evaluate import evaluate

    paths = [weights[s] for s in ("joint", "pcn", "psgn", "depth")]
    return evaluate(paths, str(eval_data), split="test", protocol="object", batch_size=4, device="cpu", seed=0, **FAST)
