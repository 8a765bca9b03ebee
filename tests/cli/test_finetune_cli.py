"""`pcfi finetune` options as a new user meets them: the default weights, the help text (--mask auto runs in
tests/training/test_finetune.py, which has a checkpoint to start from)."""

from __future__ import annotations

from typer.testing import CliRunner

from pc_from_image.cli.app import app
from pc_from_image.inference.weights import SHIPPED_WEIGHTS


def test_weights_default_to_the_environment_then_the_shipped_file(tmp_path):
    missing = tmp_path / "none.pt"
    res = CliRunner(env={"PCFI_WEIGHTS": str(missing)}).invoke(
        app, ["finetune", "--data", f"folder:{tmp_path}", "--out", str(tmp_path / "run"), "--no-progress"]
    )
    assert res.exit_code == 2
    assert res.stderr.strip().splitlines() == [f"error: {missing}: no such checkpoint file; check the path (a run folder holds last.pt and best.pt)"]


def test_help_names_the_default_terms():
    res = CliRunner(env={"COLUMNS": "200"}).invoke(app, ["finetune", "--help"])
    assert res.exit_code == 0
    text = "".join(res.stdout.split())  # click may wrap at a hyphen
    assert "silhouettetermsL_p+coverage" in text and "L_dandL_p" not in text
    assert f"default$PCFI_WEIGHTS,elsetheshipped{SHIPPED_WEIGHTS.as_posix()}" in text
    assert "--maskfile|auto" in text and "asreconstruct--maskautodoes" in text.replace("`", "").replace("pcfi", "")
    assert "--dataDIR|synth:DIR|pix3d:ROOT|folder:DIR" in text  # the kinds whose data.sources entry provides photos
