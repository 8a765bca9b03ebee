"""`pcfi calibrate`: the least-squares fit of the centre depth, and the release file it writes."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from pc_from_image.cli.app import app
from pc_from_image.training.calibration import CenterDepthLogs, fit_center_depth, relative_depth_error
from pc_from_image.training.checkpoint import load_checkpoint, load_model


def _normal_equations(logs: CenterDepthLogs) -> np.ndarray:
    # The naive reference: sums accumulated view by view, then the 3 x 3 normal equations.
    ata, aty = np.zeros((3, 3)), np.zeros(3)
    for h, f, t in zip(logs.head, logs.focal, logs.true):
        row = np.array([h, f, 1.0])
        ata += np.outer(row, row)
        aty += row * t
    return np.linalg.solve(ata, aty)


def _logs(n: int, seed: int, fit=(0.3, 0.1, 0.9), noise=0.0) -> CenterDepthLogs:
    rng = np.random.default_rng(seed)
    head, focal = rng.normal(1.1, 0.1, n), rng.normal(0.5, 0.2, n)
    true = fit[0] * head + fit[1] * focal + fit[2] + noise * rng.normal(size=n)
    return CenterDepthLogs(head, focal, true)


def test_fit_recovers_an_exact_blend():
    fit = fit_center_depth(_logs(40, 0))
    np.testing.assert_allclose(fit, (0.3, 0.1, 0.9), atol=1e-10)


def test_fit_matches_the_normal_equations_on_noisy_views():
    logs = _logs(200, 1, noise=0.05)
    np.testing.assert_allclose(fit_center_depth(logs), _normal_equations(logs), rtol=1e-9, atol=1e-12)


def test_fit_is_never_worse_than_the_head_alone_on_its_views():
    logs = _logs(200, 2, noise=0.05)
    fit = fit_center_depth(logs)
    assert relative_depth_error(logs, fit) < relative_depth_error(logs, (1.0, 0.0, 0.0))
    # the error itself against a loop
    z = [np.exp(0.5 * h + 0.2 * f + 0.1) for h, f in zip(logs.head, logs.focal)]
    expected = np.mean([abs(zi / np.exp(t) - 1) for zi, t in zip(z, logs.true)])
    assert relative_depth_error(logs, (0.5, 0.2, 0.1)) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    "logs, message",
    [
        (CenterDepthLogs(np.ones(2), np.ones(2), np.ones(2)), "at least 3 views"),
        (CenterDepthLogs(np.ones(5), np.arange(5.0), np.ones(5)), "do not vary enough"),
        (CenterDepthLogs(np.arange(5.0) + 1e-7 * np.array([1, -1, 0, 1, -1]), np.arange(5.0), np.ones(5)), "do not vary enough"),
        (CenterDepthLogs(np.array([1.0, 2, np.nan]), np.arange(3.0), np.arange(3.0)), "finite"),
        (_logs(30, 3, fit=(-0.4, 0.1, 0.9)), "carries no information"),
    ],
)
def test_fit_refuses_what_it_cannot_fit(logs, message):
    with pytest.raises(ValueError, match=message):
        fit_center_depth(logs)


def test_center_depth_logs_are_the_networks_centres(joint_run, tiny_data, tmp_path):
    from pc_from_image.data.dataset import SynthDataset
    from pc_from_image.training.calibration import center_depth_logs
    from pc_from_image.training.samples import TrainingSamples

    model, _ = load_model(joint_run(tmp_path / "run"))
    samples = TrainingSamples(SynthDataset(tiny_data, "train", preload=False, n_points=1), model.config)
    logs = center_depth_logs(model, samples, batch_size=4)
    s = model.config.depth.input_size
    with torch.no_grad():
        for i in range(len(samples)):
            item = samples[i]
            out = model.eval()(item["image"][None], item["mask"][None], item["K"][None])
            assert logs.head[i] == pytest.approx(float(torch.log(out["center"][0, 2])), rel=1e-5)
            assert logs.focal[i] == pytest.approx(float(torch.log(2 * item["K"][0] / s)), rel=1e-6)
            assert logs.true[i] == pytest.approx(float(torch.log(item["gt_center"][2])), rel=1e-6)


def test_calibrate_writes_a_release_whose_centre_uses_the_fit(joint_run, tiny_data, tmp_path, monkeypatch):
    import pc_from_image.training.calibration as calibration

    src, dst = joint_run(tmp_path / "run"), tmp_path / "cal.pt"
    # An untrained head only echoes 2 fx / S, which the fit refuses (above); the file plumbing is what is tested here.
    seen = []
    monkeypatch.setattr(calibration, "fit_center_depth", lambda logs: seen.append(logs) or (0.5, 0.1, 0.3))
    result = CliRunner().invoke(app, ["calibrate", str(src), "--data", str(tiny_data), "--split", "train", "--out", str(dst)])
    assert result.exit_code == 0, result.output
    assert "0.5000 log z_head + 0.1000 log(2 fx / S) + 0.3000" in result.output and seen[0].head.shape == (6,)
    rel = load_checkpoint(dst)
    assert rel["config"]["model"]["depth"]["center_depth_fit"] == [0.5, 0.1, 0.3]
    assert rel["release"]["settings"] == {"depth.center_depth_fit": [0.5, 0.1, 0.3]}
    # same weights; the calibrated network's centre depth is the fit applied to the head's
    m_src, _ = load_model(src)
    m_cal, _ = load_model(dst)
    s = m_src.config.depth.input_size
    g = torch.Generator().manual_seed(0)
    image, mask = torch.rand(2, 3, s, s, generator=g), torch.ones(2, 1, s, s)
    K = torch.tensor([[40.0, 40.0, s / 2, s / 2], [55.0, 55.0, s / 2, s / 2]])
    with torch.no_grad():
        z_head = m_src.eval()(image, mask, K)["center"][:, 2].double()
        z_cal = m_cal.eval()(image, mask, K)["center"][:, 2].double()
    expected = torch.exp(0.5 * torch.log(z_head) + 0.1 * torch.log(2 * K[:, 0].double() / s) + 0.3)
    torch.testing.assert_close(z_cal, expected, rtol=2e-3, atol=0)  # fp16 weights in the release


def test_calibrate_cli_errors_are_one_line(tiny_data, tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    result = CliRunner().invoke(app, ["calibrate", str(bad), "--data", str(tiny_data), "--out", str(tmp_path / "o.pt")])
    assert result.exit_code == 2
    assert str(bad) in result.output and "Traceback" not in result.output
    assert not (tmp_path / "o.pt").exists()
    result = CliRunner().invoke(app, ["calibrate", str(bad), "--data", str(tiny_data), "--out", str(tmp_path / "o.pt"), "--items", "2"])
    assert result.exit_code == 2 and "--items" in result.output
    result = CliRunner().invoke(app, ["calibrate", str(bad), "--data", str(tiny_data), "--out", str(tmp_path / "o.pt"), "--split", "tset"])
    assert result.exit_code == 2 and "--split" in result.output
