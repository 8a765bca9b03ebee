"""Tiny random-init checkpoints and photos generated at test time, for the inference tests."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from inference_helpers import make_checkpoint  # noqa: E402


@pytest.fixture(scope="session")
def tiny_weights(tmp_path_factory) -> Path:
    """A 'pipeline' checkpoint (random init) of a network on 32 x 32 crops predicting 64 points."""
    return make_checkpoint(tmp_path_factory.mktemp("weights") / "tiny.pt")


@pytest.fixture
def rng():
    return np.random.default_rng(0)
