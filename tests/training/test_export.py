"""Release files: no training state, fp16 weights, still a checkpoint every command reads."""

from __future__ import annotations

import torch
from typer.testing import CliRunner

from pc_from_image.cli.app import app
from pc_from_image.training.checkpoint import load_checkpoint, load_model
from pc_from_image.training.export import export_checkpoint


def test_export_drops_training_state_and_keeps_the_network(joint_run, tmp_path):
    src = joint_run(tmp_path / "run")
    info = export_checkpoint(src, tmp_path / "release.pt")
    rel = load_checkpoint(tmp_path / "release.pt")
    full = load_checkpoint(src)
    assert "optimizer" in full and not {"optimizer", "rng", "scaler"} & set(rel)
    assert rel["config"] == full["config"] and rel["preprocessing"] == full["preprocessing"]
    assert all(v.dtype == torch.float16 for v in rel["model"].values() if v.is_floating_point())
    assert info["bytes"] < (src).stat().st_size / 2
    # the fp16 weights equal the float32 ones to fp16 rounding, and the network runs the same
    m_full, _ = load_model(src)
    m_rel, _ = load_model(tmp_path / "release.pt")
    for (k, a), (_, b) in zip(m_full.state_dict().items(), m_rel.state_dict().items()):
        if a.is_floating_point():
            assert b.dtype == torch.float32
            torch.testing.assert_close(b, a.half().float(), rtol=0, atol=0, msg=k)
    s = full["preprocessing"]["input_size"]
    g = torch.Generator().manual_seed(0)
    image = torch.rand(1, 3, s, s, generator=g)
    mask = torch.zeros(1, 1, s, s, dtype=torch.bool)
    mask[..., s // 4 : 3 * s // 4, s // 4 : 3 * s // 4] = True
    K = torch.tensor([[s * 1.2, s * 1.2, s / 2, s / 2]])
    with torch.inference_mode():
        pa, pb = m_full(image, mask, K)["points"], m_rel(image, mask, K)["points"]
    assert (pa - pb).abs().max() < 5e-2  # fp16 weights: small, bounded change of the output


def test_export_cli(joint_run, tmp_path):
    src = joint_run(tmp_path / "run")
    res = CliRunner().invoke(app, ["export", str(src), "--out", str(tmp_path / "w.pt")])
    assert res.exit_code == 0, res.output
    assert "wrote" in res.output and (tmp_path / "w.pt").is_file()
    bad = CliRunner().invoke(app, ["export", str(tmp_path / "missing.pt"), "--out", str(tmp_path / "x.pt")])
    assert bad.exit_code == 2 and "missing.pt" in bad.output and not (tmp_path / "x.pt").exists()


def test_export_set_changes_a_setting_that_shapes_no_weight(joint_run, tmp_path):
    src = joint_run(tmp_path / "run")
    res = CliRunner().invoke(app, ["export", str(src), "--out", str(tmp_path / "w.pt"), "--set", "depth.flip_test=true"])
    assert res.exit_code == 0, res.output
    model, ckpt = load_model(tmp_path / "w.pt")
    assert model.config.depth.flip_test is True and ckpt["release"]["settings"] == {"depth.flip_test": True}
    assert load_checkpoint(src)["config"]["model"]["depth"]["flip_test"] is False  # the source is untouched


def test_export_set_refuses_a_setting_that_changes_the_weights(joint_run, tmp_path):
    src = joint_run(tmp_path / "run")
    res = CliRunner().invoke(app, ["export", str(src), "--out", str(tmp_path / "w.pt"), "--set", "depth.center_hidden=4"])
    assert res.exit_code == 2 and not (tmp_path / "w.pt").exists()
    assert "depth.center_hidden" in res.output and "shape" in res.output
    narrower = CliRunner().invoke(app, ["export", str(src), "--out", str(tmp_path / "w.pt"), "--set", "depth.width=0.03"])
    assert narrower.exit_code == 2 and "only grow" in narrower.output and not (tmp_path / "w.pt").exists()
    typo = CliRunner().invoke(app, ["export", str(src), "--out", str(tmp_path / "w.pt"), "--set", "depth.flip=true"])
    assert typo.exit_code == 2 and "flip_test" in typo.output


def test_export_set_depth_width_widens_the_trained_depth_network(joint_run, tmp_path):
    src = joint_run(tmp_path / "run")
    res = CliRunner().invoke(app, ["export", str(src), "--out", str(tmp_path / "w.pt"), "--dtype", "float32", "--set", "depth.width=0.125"])
    assert res.exit_code == 0, res.output
    narrow, _ = load_model(src)
    wide, ckpt = load_model(tmp_path / "w.pt")
    assert wide.config.depth.width == 0.125 and ckpt["release"]["settings"] == {"depth.width": 0.125}
    n_params = [sum(p.numel() for p in m.depth_net.parameters()) for m in (narrow, wide)]
    assert n_params[1] > 3 * n_params[0]
    # Everything but the depth network is copied as it is.
    rest = [(k, v) for k, v in narrow.state_dict().items() if not k.startswith("depth_net.")]
    assert rest and all(torch.equal(v, wide.state_dict()[k]) for k, v in rest)
    s = ckpt["preprocessing"]["input_size"]
    image = torch.rand(2, 3, s, s, generator=torch.Generator().manual_seed(1))
    mask = torch.zeros(2, 1, s, s, dtype=torch.bool)
    mask[..., 4:28, 6:26] = True
    with torch.inference_mode():
        (d0, c0), (d1, c1) = narrow.depth_net(image, mask), wide.depth_net(image, mask)
    # The widened network computes the same depth and centre up to the symmetry-breaking noise (1 %).
    assert (d0 - d1).abs().mean() < 0.05 * d0.abs().mean() and (c0 - c1).abs().max() < 0.05 * c0.abs().max() + 1e-3
