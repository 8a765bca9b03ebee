"""inference.Reconstructor: loads a checkpoint once, batches, results consistent with the model and geometry."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from inference_helpers import TINY_N, TINY_S, make_checkpoint, save_pair, tiny_config
from pc_from_image.devices import resolve_device
from pc_from_image.inference.reconstructor import Reconstructor, file_sha256
from pc_from_image.preprocess.prepare import prepare
from pc_from_image.training.checkpoint import CheckpointError


@pytest.fixture(scope="module")
def prepared(tmp_path_factory, tiny_weights):
    folder = tmp_path_factory.mktemp("photos")
    rec = Reconstructor(tiny_weights, device="cpu", batch_size=2)
    items = []
    for i, (w, h) in enumerate([(160, 120), (120, 160), (90, 90)]):
        photo, mask = save_pair(folder, f"p{i}", w, h)
        items.append(prepare(photo, mask, preprocessing=rec.preprocessing))
    return rec, items


def test_loads_config_and_preprocessing_from_the_checkpoint(tiny_weights):
    rec = Reconstructor(tiny_weights, device="cpu")
    assert rec.preprocessing.input_size == TINY_S and rec.num_points == TINY_N
    assert rec.config.to_dict() == tiny_config().to_dict()
    assert rec.info["sha256"] == file_sha256(tiny_weights) and len(rec.info["sha256"]) == 64
    assert rec.info["stage"] == "joint" and rec.info["preset"] == "cpu"
    assert not rec.model.training


def test_batches_equal_single_runs_and_the_model(prepared):
    rec, items = prepared
    batched = rec.reconstruct(items)  # batch size 2: batches of 2 and 1
    assert len(batched) == 3
    for item, res in zip(items, batched):
        single = rec.reconstruct([item])[0]
        np.testing.assert_allclose(res.points, single.points, atol=1e-5)
        with torch.no_grad():
            out = rec.model(
                torch.from_numpy(item.image)[None], torch.from_numpy(item.mask)[None, None].float(),
                torch.tensor(item.K.as_vector()[None], dtype=torch.float32),
            )
        np.testing.assert_allclose(res.points, out["points"][0].double().numpy(), atol=1e-5)
        assert res.points.shape == (TINY_N, 3)
        assert res.partial.shape == (int(item.mask.sum()), 3) and res.partial_colors.shape == res.partial.shape
        np.testing.assert_array_equal(res.partial_colors, item.rgb[item.mask])
        assert (res.depth_rel[~item.mask] == 0).all()


def test_partial_points_project_onto_their_mask_pixels(prepared):
    """partial + C(center) is the camera frame; projecting it with the crop K lands on the pixel
    centres of the mask, and its z is the reported camera depth."""
    rec, items = prepared
    for item, res in zip(items, rec.reconstruct(items)):
        cam = res.partial + res.camera_offset(item.K)
        u = item.K.fx * cam[:, 0] / cam[:, 2] + item.K.cx
        v = item.K.fy * cam[:, 1] / cam[:, 2] + item.K.cy
        ys, xs = np.nonzero(item.mask)
        np.testing.assert_allclose(u, xs + 0.5, atol=1e-3)
        np.testing.assert_allclose(v, ys + 0.5, atol=1e-3)
        np.testing.assert_allclose(cam[:, 2], res.camera_depth()[item.mask], rtol=1e-5)


def test_checkpoint_problems(tmp_path, tiny_weights):
    with pytest.raises(CheckpointError, match="no such checkpoint file"):
        Reconstructor(tmp_path / "missing.pt", device="cpu")
    cut = tmp_path / "cut.pt"
    cut.write_bytes(tiny_weights.read_bytes()[:5000])
    with pytest.raises(CheckpointError, match="truncated or corrupt") as err:
        Reconstructor(cut, device="cpu")
    assert str(err.value).startswith(str(cut)) and "\n" not in str(err.value)
    psgn = make_checkpoint(tmp_path / "psgn.pt", kind="psgn", overrides={"psgn.width": 0.0625, "psgn.deconv_grid": 4, "psgn.num_points": 64})
    with pytest.raises(CheckpointError, match="is a 'psgn' checkpoint"):
        Reconstructor(psgn, device="cpu")
    other = make_checkpoint(tmp_path / "other.pt", state_from=tiny_config({"depth.width": 0.125}))
    with pytest.raises(CheckpointError, match="weights do not fit the network"):
        Reconstructor(other, device="cpu")
    with pytest.raises(ValueError, match="batch_size"):
        Reconstructor(tiny_weights, device="cpu", batch_size=0)


def test_devices():
    assert resolve_device("cpu") == torch.device("cpu")
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    with pytest.raises(ValueError, match="device must be one of"):
        resolve_device("tpu")
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="torch sees no CUDA GPU"):
            resolve_device("cuda")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")
def test_cuda_matches_cpu(prepared, tiny_weights):
    rec, items = prepared
    gpu = Reconstructor(tiny_weights, device="cuda", batch_size=3)
    for a, b in zip(rec.reconstruct(items), gpu.reconstruct(items)):
        np.testing.assert_allclose(a.points, b.points, atol=1e-3)
        np.testing.assert_allclose(a.depth_rel, b.depth_rel, atol=1e-3)
