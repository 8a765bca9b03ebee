"""The ablation scripts end to end on a tiny data set and tiny checkpoints (tables, JSON, PNGs)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "evaluation"))
sys.path.insert(0, str(REPO / "bench" / "ablations"))

from evaluation_helpers import make_eval_checkpoint, make_eval_data  # noqa: E402

pytest.importorskip("matplotlib")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("ablate")
    data = make_eval_data(root / "synth")
    return data, {s: make_eval_checkpoint(root / s / "best.pt", s, seed=i) for i, s in enumerate(("joint", "pcn"))}


def test_methods_writes_one_row_per_checkpoint(tiny, tmp_path):
    import methods

    data, w = tiny
    methods.main(["--name", "enc", "--title", "Encoders", "--method", f"grid={w['joint']}", "--method", f"pcn={w['pcn']}",
                  "--data", str(data), "--limit", "3", "--out", str(tmp_path)])
    report = json.loads((tmp_path / "enc.json").read_text())
    assert [m["label"] for m in report["methods"]] == ["grid", "pcn"]
    assert all(m["means"]["CD x1000"] > 0 for m in report["methods"])
    md = (tmp_path / "enc.md").read_text()
    assert "| grid |" in md and "| pcn |" in md and "command: `python bench/ablations/methods.py" in md
    assert (tmp_path / "enc.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "enc" / "results.md").exists()


def test_robustness_noise_sweep_degrades_with_lower_psnr(tiny, tmp_path):
    import robustness

    data, w = tiny
    robustness.main(["--weights", str(w["joint"]), "--data", str(data), "--limit", "2", "--out", str(tmp_path), "--only", "noise", "--emd-points", "64"])
    report = json.loads((tmp_path / "noise.json").read_text())
    psnrs = [r["setting"]["depth_noise_psnr"] for r in report["rows"]]
    assert psnrs == list(robustness.PSNRS)
    clean = report["clean"]["means"]["depth MAE x10"]
    # Noise at 20 dB must move the measured depth error away from the clean one; 50 dB barely.
    by = {r["setting"]["depth_noise_psnr"]: r["means"]["depth MAE x10"] for r in report["rows"]}
    assert abs(by[20.0] - clean) > abs(by[50.0] - clean)
    assert (tmp_path / "noise.png").exists() and "| 20 dB |" in (tmp_path / "noise.md").read_text()
