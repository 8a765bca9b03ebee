"""The Python API: pcfi.load(), reconstruct(path | PIL | array), the Result, colours, lazy import."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from inference_helpers import TINY_N, TINY_S, l_shape_photo, save_pair
from pc_from_image.geometry.camera import Intrinsics
from pc_from_image.inference.colors import ColorRule, point_colors
from pc_from_image.inference.weights import SHIPPED_WEIGHTS
from pc_from_image.io.clouds import load_colored_cloud
from pc_from_image.preprocess.prepare import prepare

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def model(tiny_weights):
    import pc_from_image as pcfi

    return pcfi.load(tiny_weights, device="cpu")


def test_import_is_torch_free_and_load_is_lazy(tiny_weights):
    code = (
        "import sys, json, pc_from_image as pcfi\n"
        "before = 'torch' in sys.modules\n"
        f"m = pcfi.load({str(tiny_weights)!r}, device='cpu')\n"
        "print(json.dumps({'torch_at_import': before, 'type': type(m).__name__,\n"
        "    'training': sorted(k for k in sys.modules if k.startswith('pc_from_image.training'))}))\n"
    )
    out = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=REPO).stdout)
    assert out == {"torch_at_import": False, "type": "Reconstructor", "training": []}


def test_path_pil_and_array_give_the_same_reconstruction(tmp_path, model):
    photo, mask = save_pair(tmp_path, "p")
    by_path = model.reconstruct(photo, mask)
    by_pil = model.reconstruct(Image.open(photo), Image.open(mask))
    by_array = model.reconstruct(np.asarray(Image.open(photo)), np.asarray(Image.open(mask)) > 0)
    for other in (by_pil, by_array):
        np.testing.assert_array_equal(other.points, by_path.points)
        np.testing.assert_array_equal(other.colors, by_path.colors)
        np.testing.assert_array_equal(other.partial, by_path.partial)
        np.testing.assert_array_equal(other.depth, by_path.depth)
        assert other.intrinsics == by_path.intrinsics
    assert by_path.points.shape == (TINY_N, 3) and by_path.colors.shape == (TINY_N, 3) and by_path.colors.dtype == np.uint8
    assert by_path.depth.shape == (120, 160) and by_path.intrinsics.width == 160  # aligned with the photo
    assert by_array.prepared.mask_source == "memory" and by_path.prepared.mask_source == "file"


def test_alpha_channel_is_the_mask_in_memory_too(tmp_path, model):
    rgb, mask = l_shape_photo()
    rgba = np.dstack([rgb, np.where(mask, 255, 0).astype(np.uint8)])
    Image.fromarray(rgba).save(tmp_path / "cut.png")
    from_file = model.reconstruct(tmp_path / "cut.png")
    from_array = model.reconstruct(rgba)
    np.testing.assert_array_equal(from_array.points, from_file.points)
    np.testing.assert_array_equal(from_array.photo_mask(), mask)
    with pytest.raises(ValueError, match=r"<array>: no mask: the image has no alpha channel; pass mask="):
        model.reconstruct(rgb)


def test_bad_inputs_raise_precise_errors(model):
    rgb, mask = l_shape_photo()
    with pytest.raises(ValueError, match=r"must be uint8"):
        model.reconstruct(rgb.astype(np.float32), mask)
    with pytest.raises(ValueError, match=r"\(H, W, 3\) RGB or \(H, W, 4\) RGBA, got shape \(120, 160\)"):
        model.reconstruct(rgb[..., 0], mask)
    with pytest.raises(ValueError, match=r"<mask array>: mask is 10x10, photo is 160x120"):
        model.reconstruct(rgb, np.ones((10, 10), bool))
    with pytest.raises(ValueError, match="needs the network's preprocessing"):
        prepare(rgb, mask)


def test_save_writes_the_coloured_cloud_by_suffix(tmp_path, model):
    photo, mask = save_pair(tmp_path, "p")
    res = model.reconstruct(photo, mask)
    for suffix in (".ply", ".obj", ".npz", ".glb"):
        points, colors = load_colored_cloud(res.save(tmp_path / f"c{suffix}"))
        np.testing.assert_allclose(points, res.points, atol=1e-6)
        np.testing.assert_array_equal(colors, res.colors)
    cam, _ = load_colored_cloud(res.save(tmp_path / "cam.npz", frame="camera"))
    np.testing.assert_allclose(cam, res.points + res.center)
    with pytest.raises(ValueError, match="cannot infer a point-cloud format from suffix '.xyz'"):
        res.save(tmp_path / "c.xyz")


def test_photo_depth_equals_the_crop_depth_when_the_crop_is_not_resized(tmp_path, tiny_weights):
    """A 26 px object gives a crop of exactly S = 32 photo pixels: every photo pixel centre is a crop
    pixel centre, so the photo-aligned depth must be the crop depth itself inside the mask."""
    import pc_from_image as pcfi

    model = pcfi.load(tiny_weights, device="cpu", batch_size=1)
    rgb = np.full((64, 80, 3), 40, np.uint8)
    mask = np.zeros((64, 80), bool)
    mask[20:46, 30:45] = True
    mask[20:28, 30:56] = True  # bbox 26 x 26
    res = model.reconstruct(rgb, mask)
    x0, y0, side = res.prepared.crop_box
    assert side == TINY_S
    crop = res.crop_depth
    window = res.depth[y0 : y0 + side, x0 : x0 + side]
    np.testing.assert_allclose(window[res.mask], crop[res.mask], rtol=1e-6)
    assert (res.depth[~mask] == 0).all() and (res.depth[mask] > 0).all()


class _OnTheSurface:
    """Wraps the network so its completed points are known: the first N visible-surface points,
    every second one pushed 0.5 object radii behind the surface (so hidden). A random-init
    network's points need not project into the mask at all."""

    def __init__(self, net):
        self.net = net

    def __call__(self, image, mask, K):
        import torch

        out = dict(self.net(image, mask, K))
        points = []
        for partial, valid in zip(out["partial"], out["partial_valid"]):
            on = partial[valid][:TINY_N].clone()
            on[1::2, 2] += 0.5
            points.append(on)
        out["points"] = torch.stack(points)
        return out


def test_visible_points_take_the_photo_pixel_hidden_ones_the_nearest_visible_colour(tmp_path, tiny_weights):
    """Random pixel colours, crop not resized (so crop pixel = photo pixel): a visible point's
    colour must be the photo's pixel at its projection through the photo's K; a hidden one's that
    of the nearest partial-cloud (visible-surface) point."""
    import pc_from_image as pcfi

    rng = np.random.default_rng(3)
    rgb = rng.integers(0, 256, (64, 80, 3), dtype=np.uint8)
    mask = np.zeros((64, 80), bool)
    mask[20:46, 30:45] = True
    mask[20:28, 30:56] = True
    model = pcfi.load(tiny_weights, device="cpu", batch_size=1)
    model.model = _OnTheSurface(model.model)
    res = model.reconstruct(rgb, mask)
    assert res.prepared.crop_box[2] == TINY_S
    assert res.visible.tolist() == [True, False] * (TINY_N // 2)
    cam = res.points + res.center
    K = res.intrinsics
    u = np.floor(K.fx * cam[:, 0] / cam[:, 2] + K.cx).astype(int)
    v = np.floor(K.fy * cam[:, 1] / cam[:, 2] + K.cy).astype(int)
    seen = res.visible
    assert mask[v[seen], u[seen]].all()
    np.testing.assert_array_equal(res.colors[seen], rgb[v[seen], u[seen]])
    partial_cam = res.partial + res.center
    d = ((cam[~seen][:, None, :] - partial_cam[None]) ** 2).sum(-1)
    np.testing.assert_array_equal(res.colors[~seen], res.partial_colors[d.argmin(1)])


def test_depth_tolerance_decides_what_is_hidden():
    """A 4 x 4 crop seeing a wall at depth 2: a point on it is visible, one 0.5 behind is hidden
    (tolerance 0.1) and takes the colour of the nearest wall point, one outside the mask is hidden."""
    K = Intrinsics(fx=4.0, fy=4.0, cx=2.0, cy=2.0, width=4, height=4)
    rgb = np.arange(48, dtype=np.uint8).reshape(4, 4, 3)
    mask = np.zeros((4, 4), bool)
    mask[1:3, 1:3] = True
    depth = np.where(mask, 2.0, 0.0)
    ys, xs = np.nonzero(mask)
    partial = np.stack([(xs + 0.5 - 2.0) / 4.0 * 2.0, (ys + 0.5 - 2.0) / 4.0 * 2.0, np.full(len(xs), 2.0)], axis=1)
    points = np.array([partial[0], partial[3] + [0, 0, 0.5], [-0.95, -0.95, 2.0]])  # on, behind, outside the mask
    colors, visible = point_colors(points, K, rgb, mask, depth, partial, rgb[mask], ColorRule(0.1))
    assert visible.tolist() == [True, False, False]
    np.testing.assert_array_equal(colors[0], rgb[1, 1])
    np.testing.assert_array_equal(colors[1], rgb[2, 2])  # behind pixel (2, 2): its colour via the nearest wall point
    np.testing.assert_array_equal(colors[2], rgb[1, 1])  # nearest wall point to the top-left outsider
    with pytest.raises(ValueError, match="depth_tolerance must be finite and >= 0"):
        ColorRule(-1.0)


def _python_blocks(markdown: str) -> list[str]:
    blocks = []
    for part in markdown.split("```python\n")[1:]:
        blocks.append(part[: part.index("```")])
    return blocks


def test_readme_python_examples_run(tmp_path):
    """Every ```python block of README.md, executed as written, each in a fresh interpreter."""
    import os

    blocks = _python_blocks((REPO / "README.md").read_text())
    assert len(blocks) >= 2  # the first lines and the Python section
    if not (REPO / SHIPPED_WEIGHTS).is_file():
        pytest.skip("the shipped weights are not in this checkout")
    (tmp_path / "examples").symlink_to(REPO / "examples")  # the examples' relative paths; outputs stay out of the repo
    env = {k: v for k, v in os.environ.items() if k != "PCFI_WEIGHTS"}
    for i, code in enumerate(blocks):
        script = tmp_path / f"readme_{i}.py"
        script.write_text(code)
        before = {p.name for p in tmp_path.iterdir()}
        done = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=300, env=env)
        assert done.returncode == 0, f"README block {i}: {done.stderr[-2000:]}"
        clouds = [tmp_path / n for n in {p.name for p in tmp_path.iterdir()} - before if n.endswith((".ply", ".glb", ".npz"))]
        assert clouds, f"README block {i} wrote no cloud"
        for cloud in clouds:
            points, colors = load_colored_cloud(cloud)
            assert points.shape[1] == 3 and colors is not None and len(colors) == len(points)
