"""What the `pcfi reconstruct` CLI test modules share: the runner and the tiny checkpoint fixture."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "inference"))

from inference_helpers import make_checkpoint  # noqa: E402
from pc_from_image.cli.app import app  # noqa: E402

# A wide terminal keeps rich from wrapping the lines the tests match; no $PCFI_WEIGHTS from the shell.
runner = CliRunner(env={"COLUMNS": "200", "PCFI_WEIGHTS": ""})


def run_reconstruct(*args, **kw):
    """`pcfi reconstruct ARGS...` through the CliRunner (args may be paths)."""
    return runner.invoke(app, ["reconstruct", *map(str, args)], **kw)


@pytest.fixture(scope="module")
def weights(tmp_path_factory) -> Path:
    """A tiny pipeline checkpoint, written once per test module."""
    return make_checkpoint(tmp_path_factory.mktemp("w") / "tiny.pt")
