"""io.images: header probing, bounded decoding (JPEG DCT scaling) with exact geometry, modes, mask rules."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from pc_from_image.geometry.camera import Intrinsics
from pc_from_image.io.images import (
    ImageFileError,
    load_upright,
    mask_from_file,
    mask_values,
    probe_photo,
    rgb_array,
    upsample_mask,
)

# Pillow's exif_transpose method for each orientation, inverted: stored = INVERSE[o](upright).
INVERSE = {
    1: None,
    2: Image.Transpose.FLIP_LEFT_RIGHT,
    3: Image.Transpose.ROTATE_180,
    4: Image.Transpose.FLIP_TOP_BOTTOM,
    5: Image.Transpose.TRANSPOSE,
    6: Image.Transpose.ROTATE_90,
    7: Image.Transpose.TRANSVERSE,
    8: Image.Transpose.ROTATE_270,
}


def _exif(orientation: int) -> Image.Exif:
    ex = Image.Exif()
    ex[0x0112] = orientation
    return ex


def _centroid(image) -> np.ndarray:
    """Luminance centroid in continuous pixel coordinates (pixel i covers [i, i + 1))."""
    g = np.asarray(image.convert("L")).astype(np.float64)
    ys, xs = np.mgrid[: g.shape[0], : g.shape[1]]
    return np.array([(g * (xs + 0.5)).sum() / g.sum(), (g * (ys + 0.5)).sum() / g.sum()])


def test_text_file_named_jpg_is_one_clear_error(tmp_path):
    bad = tmp_path / "notes.jpg"
    bad.write_text("not an image\n")
    with pytest.raises(ImageFileError) as err:
        probe_photo(bad)
    assert str(err.value).startswith(f"{bad}: not an image Pillow can read")
    assert "\n" not in str(err.value)


def test_missing_and_directory(tmp_path):
    with pytest.raises(ImageFileError, match="no such file"):
        probe_photo(tmp_path / "nope.png")
    with pytest.raises(ImageFileError, match="is a directory"):
        probe_photo(tmp_path)


def test_truncated_jpeg_fails_on_decode_not_on_probe(tmp_path):
    rgb = np.random.default_rng(0).integers(0, 255, (96, 128, 3), dtype=np.uint8)
    full = tmp_path / "full.jpg"
    Image.fromarray(rgb).save(full, quality=90)
    cut = tmp_path / "cut.jpg"
    cut.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    info = probe_photo(cut)  # the header is intact
    assert info.size == (128, 96)
    for scale in (1, 2):
        with pytest.raises(ImageFileError, match="truncated or corrupt") as err:
            load_upright(info, scale)
        assert str(err.value).startswith(str(cut))


@pytest.mark.parametrize("orientation", [1, 2, 3, 5, 6, 8])
@pytest.mark.parametrize("scale", [2, 4, 8])
def test_jpeg_draft_is_a_pure_scale_after_orientation(tmp_path, orientation, scale):
    """Pixel i of the 1/s decode covers [x0 + s i, x0 + s (i + 1)) of the full upright photo:
    a bright pattern's centroid maps exactly (203 x 157 is divisible by none of 2, 4, 8)."""
    g = np.zeros((157, 203), np.uint8)
    g[30:61, 50:71] = 255
    g[100:110, 150:190] = 255
    path = tmp_path / "d.jpg"
    Image.fromarray(np.repeat(g[..., None], 3, 2)).save(path, quality=100, subsampling=0, exif=_exif(orientation))
    info = probe_photo(path)
    full = load_upright(info, 1)
    up = load_upright(info, scale)
    assert up.full_size == full.image.size == info.size
    predicted = np.array(up.origin) + scale * _centroid(up.image)
    np.testing.assert_allclose(predicted, _centroid(full.image), atol=0.1)
    if up.origin != (0, 0):  # the shift is needed: without it the centroid is off by whole pixels
        assert np.abs(scale * _centroid(up.image) - _centroid(full.image)).max() > 0.5
    K = Intrinsics.from_focal(300.0, *info.size)
    Kw = up.intrinsics(K)
    assert (Kw.width, Kw.height) == up.image.size
    assert Kw.fx == pytest.approx(300.0 / scale, rel=1e-12)
    assert Kw.cx == pytest.approx((K.cx - up.origin[0]) / scale, rel=1e-12)
    assert Kw.cy == pytest.approx((K.cy - up.origin[1]) / scale, rel=1e-12)


def test_non_jpeg_cannot_be_drafted(tmp_path):
    path = tmp_path / "p.png"
    Image.new("RGB", (40, 30)).save(path)
    with pytest.raises(ValueError, match="only JPEG"):
        load_upright(probe_photo(path), 2)


def test_rgb_array_modes():
    ramp = np.arange(0, 65536, 257, dtype=np.uint16).reshape(16, 16)  # 0, 257, ..., 65535
    sixteen = Image.fromarray(ramp)
    assert sixteen.mode.startswith("I;16")
    out = rgb_array(sixteen)
    assert out.shape == (16, 16, 3) and out.dtype == np.uint8
    np.testing.assert_array_equal(out[..., 0], np.arange(256).reshape(16, 16))
    grey = np.arange(256, dtype=np.uint8).reshape(16, 16)
    np.testing.assert_array_equal(rgb_array(Image.fromarray(grey))[..., 1], grey)
    pal = Image.fromarray(grey).convert("P")
    np.testing.assert_array_equal(rgb_array(pal), np.asarray(pal.convert("RGB")))
    cmyk = Image.new("CMYK", (4, 4), (0, 255, 255, 0))  # pure red in CMYK
    np.testing.assert_array_equal(rgb_array(cmyk)[0, 0], [255, 0, 0])
    rgba = Image.new("RGBA", (4, 4), (10, 20, 30, 0))
    np.testing.assert_array_equal(rgb_array(rgba)[0, 0], [10, 20, 30])
    one = Image.fromarray(np.eye(4, dtype=bool))
    np.testing.assert_array_equal(rgb_array(one)[..., 2], np.eye(4) * 255)


def test_mask_value_rules():
    label = np.zeros((8, 8), np.uint8)
    label[2:5, 3:6] = 1  # a 0/1 label map
    truth = label.astype(bool)
    np.testing.assert_array_equal(mask_values(Image.fromarray(label), lossy=False), truth)
    np.testing.assert_array_equal(mask_values(Image.fromarray(label * 255), lossy=False), truth)
    np.testing.assert_array_equal(mask_values(Image.fromarray(label.astype(np.uint16) * 65535), lossy=False), truth)
    np.testing.assert_array_equal(mask_values(Image.fromarray(truth), lossy=False), truth)  # 1-bit
    rgba = np.zeros((8, 8, 4), np.uint8)
    rgba[..., :3] = 255  # white everywhere: only the alpha tells the object
    rgba[..., 3] = np.where(truth, 200, 100)  # 100 <= 127 is background
    np.testing.assert_array_equal(mask_values(Image.fromarray(rgba), lossy=False), truth)
    noisy = label * 250 + 3  # JPEG-like noise in the background
    np.testing.assert_array_equal(mask_values(Image.fromarray(noisy.astype(np.uint8)), lossy=True), truth)
    assert mask_values(Image.fromarray(noisy.astype(np.uint8)), lossy=False).all()


def test_upsample_mask_against_loops(tmp_path):
    path = tmp_path / "m.jpg"
    Image.new("RGB", (203, 157)).save(path, exif=_exif(3))
    info = probe_photo(path)
    up = load_upright(info, 4)
    small = np.random.default_rng(1).random((up.image.size[1], up.image.size[0])) > 0.5
    full = upsample_mask(small, up)
    ref = np.zeros((157, 203), dtype=bool)
    for y in range(157):
        for x in range(203):
            i, j = (x - up.origin[0]) // 4, (y - up.origin[1]) // 4
            if 0 <= i < small.shape[1] and 0 <= j < small.shape[0] and x >= up.origin[0] and y >= up.origin[1]:
                ref[y, x] = small[j, i]
    np.testing.assert_array_equal(full, ref)


@pytest.mark.parametrize("orientation", [3, 6, 8])
def test_mask_file_turned_alike_or_already_upright(tmp_path, orientation):
    upright = np.zeros((30, 40), bool)
    upright[5:10, 5:30] = True  # asymmetric L
    upright[5:25, 5:9] = True
    stored = Image.fromarray(upright)
    if INVERSE[orientation] is not None:
        stored = stored.transpose(INVERSE[orientation])
    photo = tmp_path / "p.png"
    Image.new("RGB", stored.size).save(photo, exif=_exif(orientation))
    info = probe_photo(photo)
    assert info.size == (40, 30)
    stored_mask = tmp_path / "stored.png"
    stored.convert("L").save(stored_mask)
    np.testing.assert_array_equal(mask_from_file(stored_mask, info), upright)
    if orientation in (6, 8):  # a mask of the upright size (not the stored one) is taken as upright
        upright_mask = tmp_path / "upright.png"
        Image.fromarray(upright).save(upright_mask)
        np.testing.assert_array_equal(mask_from_file(upright_mask, info), upright)


def test_mask_of_another_size_names_the_mask(tmp_path):
    photo = tmp_path / "p.png"
    Image.new("RGB", (40, 30)).save(photo)
    mask = tmp_path / "m.png"
    Image.new("L", (20, 15), 255).save(mask)
    with pytest.raises(ImageFileError) as err:
        mask_from_file(mask, probe_photo(photo))
    assert str(err.value).startswith(f"{mask}: mask is 20x15 but the photo p.png is 40x30")
