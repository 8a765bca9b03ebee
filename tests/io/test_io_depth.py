"""16-bit depth PNGs with the scale stored in the file; previews; atomicity."""

import os

import cv2
import numpy as np
import pytest
from PIL import Image

from pc_from_image.io import depth as depth_io
from pc_from_image.io.depth import (
    DEPTH_OFFSET_KEY,
    DEPTH_SCALE_KEY,
    DepthFileError,
    decode_depth,
    encode_depth,
    load_depth_png,
    save_depth_png,
    save_depth_preview,
)


@pytest.fixture
def scene():
    rng = np.random.default_rng(0)
    depth = 1.5 + 2.0 * rng.random((23, 31))
    mask = rng.random((23, 31)) > 0.3
    return depth, mask


def test_round_trip_error_bounded_by_half_scale(tmp_path, scene):
    depth, mask = scene
    path = save_depth_png(tmp_path / "d.png", depth, mask)
    back, valid = load_depth_png(path)
    with Image.open(path) as im:
        scale = float(im.text[DEPTH_SCALE_KEY])
    lo, hi = depth[mask].min(), depth[mask].max()
    assert scale == pytest.approx((hi - lo) / 65534, rel=1e-12)
    np.testing.assert_array_equal(valid, mask)
    err = np.abs(back - depth)[mask]
    assert err.max() <= scale / 2 * (1 + 1e-9)
    assert err.max() > scale / 10  # the bound is not vacuous: it really quantises
    assert (back[~mask] == 0).all()
    # extremes are represented exactly up to float rounding (value 1 and 65535)
    assert np.abs(back[mask].min() - lo) < 1e-12 and np.abs(back[mask].max() - hi) < 1e-12


def test_explicit_scale_millimetres(tmp_path, scene):
    depth, mask = scene
    path = save_depth_png(tmp_path / "mm.png", depth, mask, scale=0.001)
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16 and raw.shape == depth.shape
    # the plain "depth in millimetres" convention: value = round(depth / 0.001)
    np.testing.assert_array_equal(raw[mask], np.round(depth[mask] * 1000).astype(np.uint16))
    assert (raw[~mask] == 0).all()
    back, valid = load_depth_png(path)
    assert np.abs(back - depth)[mask].max() <= 0.0005 + 1e-12
    with pytest.raises(ValueError, match="outside 1..65535"):
        save_depth_png(tmp_path / "x.png", depth * 100, mask, scale=0.001)
    with pytest.raises(ValueError, match="outside 1..65535"):
        save_depth_png(tmp_path / "x.png", depth - 10, mask, scale=0.001)  # negative without offset
    assert not (tmp_path / "x.png").exists()


def test_negative_relative_depth_with_mask(tmp_path, scene):
    depth, mask = scene
    rel = depth - 2.5  # object-centred depth has both signs
    back, valid = load_depth_png(save_depth_png(tmp_path / "r.png", rel, mask))
    np.testing.assert_array_equal(valid, mask)
    assert np.abs(back - rel)[mask].max() <= np.ptp(rel[mask]) / 65534 / 2 * (1 + 1e-9)


def test_validity_without_mask():
    d = np.array([[1.0, 0.0, np.nan], [np.inf, -1.0, 2.0]])
    values, scale, offset = encode_depth(d)
    np.testing.assert_array_equal(values > 0, [[True, False, False], [False, False, True]])
    back, valid = decode_depth(values, scale, offset)
    np.testing.assert_allclose(back[valid], [1.0, 2.0], atol=1e-12)


def test_constant_and_empty_depth(tmp_path):
    d = np.full((4, 5), 0.7)
    back, valid = load_depth_png(save_depth_png(tmp_path / "c.png", d))
    assert valid.all() and np.abs(back - 0.7).max() < 1e-12
    back, valid = load_depth_png(save_depth_png(tmp_path / "e.png", d, np.zeros((4, 5), bool)))
    assert not valid.any() and (back == 0).all()


def test_png_is_plain_uint16_for_other_readers(tmp_path, scene):
    depth, mask = scene
    path = save_depth_png(tmp_path / "d.png", depth, mask)
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16 and raw.ndim == 2
    values, scale, offset = encode_depth(depth, mask)
    np.testing.assert_array_equal(raw, values)
    assert raw[mask].min() == 1 and raw[mask].max() == 65535
    with Image.open(path) as im:
        assert float(im.text[DEPTH_OFFSET_KEY]) == offset and float(im.text[DEPTH_SCALE_KEY]) == scale


def test_foreign_png_needs_scale(tmp_path):
    raw = np.array([[0, 1000], [2500, 65535]], dtype=np.uint16)
    cv2.imwrite(str(tmp_path / "f.png"), raw)
    with pytest.raises(DepthFileError, match="pass scale=") as info:
        load_depth_png(tmp_path / "f.png")
    assert str(info.value).startswith(f"{tmp_path / 'f.png'}: ") and "\n" not in str(info.value)
    back, valid = load_depth_png(tmp_path / "f.png", scale=0.001)
    np.testing.assert_allclose(back, [[0, 1.0], [2.5, 65.535]])
    np.testing.assert_array_equal(valid, [[False, True], [True, True]])


def test_load_errors(tmp_path):
    with pytest.raises(DepthFileError, match="no such file"):
        load_depth_png(tmp_path / "missing.png")
    cv2.imwrite(str(tmp_path / "rgb.png"), np.zeros((3, 3, 3), np.uint8))
    with pytest.raises(DepthFileError, match="not a 16-bit"):
        load_depth_png(tmp_path / "rgb.png")
    (tmp_path / "junk.png").write_bytes(b"junk")
    with pytest.raises(DepthFileError, match="cannot be read"):
        load_depth_png(tmp_path / "junk.png")


def test_input_validation(tmp_path, scene):
    depth, mask = scene
    with pytest.raises(ValueError, match=r"\(H, W\)"):
        save_depth_png(tmp_path / "a.png", depth[None])
    with pytest.raises(ValueError, match="mask shape"):
        save_depth_png(tmp_path / "a.png", depth, mask[:-1])
    with pytest.raises(ValueError, match="end in .png"):
        save_depth_png(tmp_path / "a.jpg", depth)
    with pytest.raises(ValueError, match="positive"):
        save_depth_png(tmp_path / "a.png", depth, scale=0.0)
    with pytest.raises(ValueError, match="needs an explicit scale"):
        save_depth_png(tmp_path / "a.png", depth, offset=1.0)
    assert os.listdir(tmp_path) == []


def test_preview(tmp_path, scene):
    depth, mask = scene
    path = save_depth_preview(tmp_path / "p.png", depth, mask)
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert img.dtype == np.uint8 and img.shape == depth.shape + (3,)
    assert (img[~mask] == 0).all()
    assert (img[mask].sum(axis=1) > 0).all()  # TURBO never maps to black
    near = np.unravel_index(np.where(mask, depth, np.inf).argmin(), depth.shape)
    far = np.unravel_index(np.where(mask, depth, -np.inf).argmax(), depth.shape)
    turbo = cv2.applyColorMap(np.array([[255, 0]], np.uint8), cv2.COLORMAP_TURBO)[0]
    np.testing.assert_array_equal(img[near], turbo[0])  # nearest = warm end
    np.testing.assert_array_equal(img[far], turbo[1])


def test_failing_png_write_leaves_nothing(tmp_path, scene, monkeypatch):
    depth, mask = scene
    from PIL import Image as PILImage

    def broken_save(self, fp, *args, **kwargs):
        with open(fp, "wb") as f:
            f.write(b"\x89PNG partial")
        raise OSError("disk full")

    monkeypatch.setattr(PILImage.Image, "save", broken_save)
    with pytest.raises(OSError, match="disk full"):
        save_depth_png(tmp_path / "d.png", depth, mask)
    assert os.listdir(tmp_path) == []
    monkeypatch.setattr(depth_io, "atomic_write_bytes", lambda p, b: (_ for _ in ()).throw(OSError("no space")))
    with pytest.raises(OSError, match="no space"):
        save_depth_preview(tmp_path / "p.png", depth, mask)
    assert os.listdir(tmp_path) == []
