"""preprocess.prepare: crop geometry (every pixel's ray kept), orientation, modes, masks, focal, memory."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from PIL import Image

from inference_helpers import l_shape_photo
from pc_from_image.geometry.crop import DEFAULT_CROP_MARGIN, crop_and_resize, mask_bbox, square_crop_box
from pc_from_image.io.images import ImageFileError
from pc_from_image.preprocess.prepare import AUTO, FocalOptions, Preprocessing, prepare

PRE = Preprocessing(32, (0.485, 0.456, 0.406), (0.229, 0.224, 0.225))
INVERSE = {3: Image.Transpose.ROTATE_180, 6: Image.Transpose.ROTATE_90, 8: Image.Transpose.ROTATE_270}


def _exif(orientation: int) -> Image.Exif:
    ex = Image.Exif()
    ex[0x0112] = orientation
    return ex


def _write(folder, name, rgb, mask, photo_ext=".png", orientation=1, **save):
    """Photo + mask stored so that they display as (rgb, mask) after EXIF orientation."""
    photo_img, mask_img = Image.fromarray(rgb), Image.fromarray(mask.astype(np.uint8) * 255)
    if orientation != 1:
        photo_img, mask_img = photo_img.transpose(INVERSE[orientation]), mask_img.transpose(INVERSE[orientation])
        save["exif"] = _exif(orientation)
    photo = folder / f"{name}{photo_ext}"
    photo_img.save(photo, **save)
    mask_path = folder / f"{name}_mask.png"
    mask_img.save(mask_path)
    return photo, mask_path


def _rays(K, uv):
    """Unit rays through continuous pixel coordinates uv (P, 2) of an Intrinsics."""
    d = np.stack([(uv[:, 0] - K.cx) / K.fx, (uv[:, 1] - K.cy) / K.fy, np.ones(len(uv))], axis=1)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _check_rays(p):
    """Every S x S pixel centre's ray (crop K) equals the ray (full-photo K) of the source position
    it samples, found independently from the crop box: X = x0 + (u + 0.5) * size / S."""
    S = p.mask.shape[0]
    v, u = np.mgrid[:S, :S]
    uv = np.stack([u.ravel() + 0.5, v.ravel() + 0.5], axis=1).astype(np.float64)
    x0, y0, size = p.crop_box
    src = np.stack([x0 + uv[:, 0] * size / S, y0 + uv[:, 1] * size / S], axis=1)
    np.testing.assert_allclose(_rays(p.K, uv), _rays(p.K_full, src), rtol=0, atol=1e-12)


def test_png_crop_is_the_geometry_rule_and_keeps_rays(tmp_path):
    rgb, mask = l_shape_photo(160, 120)
    photo, mask_path = _write(tmp_path, "a", rgb, mask)
    p = prepare(photo, mask_path, preprocessing=PRE)
    assert p.image.shape == (3, 32, 32) and p.image.dtype == np.float32
    assert p.mask.shape == (32, 32) and p.mask.dtype == bool and p.rgb.shape == (32, 32, 3)
    assert p.working_scale == 1 and p.mask_source == "file" and p.margin == DEFAULT_CROP_MARGIN
    box = square_crop_box(mask_bbox(mask), 160, 120, DEFAULT_CROP_MARGIN)
    assert p.crop_box == box and p.mask_bbox == mask_bbox(mask)
    ref_rgb, ref_K = crop_and_resize(rgb, p.K_full, box, 32)
    ref_mask, _ = crop_and_resize(mask, p.K_full, box, 32)
    np.testing.assert_array_equal(p.rgb, ref_rgb)
    np.testing.assert_array_equal(p.mask, ref_mask)
    assert p.K == ref_K
    mean, std = np.array(PRE.mean).reshape(3, 1, 1), np.array(PRE.std).reshape(3, 1, 1)
    np.testing.assert_allclose(p.image * std + mean, p.rgb.transpose(2, 0, 1) / 255.0, atol=1e-6)
    _check_rays(p)


@pytest.mark.parametrize("orientation", [1, 3, 6, 8])
def test_jpeg_decoded_small_keeps_rays_and_mask_alignment(tmp_path, orientation):
    """A JPEG decoded at 1/4 (DCT scaling): the image (small decode) and the mask (full size) are
    cut by independent paths; their object pixels agree, and every pixel keeps its ray."""
    rgb, mask = l_shape_photo(403, 301)
    photo, mask_path = _write(tmp_path, "j", rgb, mask, ".jpg", orientation, quality=95)
    p = prepare(photo, mask_path, preprocessing=PRE)
    assert p.working_scale > 1
    assert p.info.size == (403, 301) and p.info.orientation == orientation
    _check_rays(p)
    red = (p.rgb[..., 0] > 128) & (p.rgb[..., 2] < 128)
    inter, union = (red & p.mask).sum(), (red | p.mask).sum()
    assert inter / union > 0.9


@pytest.mark.parametrize("orientation", [3, 6, 8])
def test_exif_orientation_turns_photo_and_mask_alike(tmp_path, orientation):
    rgb, mask = l_shape_photo(160, 120)
    upright = prepare(*_write(tmp_path, "up", rgb, mask), preprocessing=PRE)
    turned = prepare(*_write(tmp_path, f"o{orientation}", rgb, mask, orientation=orientation), preprocessing=PRE)
    assert turned.info.orientation == orientation and turned.info.size == (160, 120)
    np.testing.assert_array_equal(turned.mask, upright.mask)
    np.testing.assert_array_equal(turned.rgb, upright.rgb)
    assert turned.K == upright.K and turned.crop_box == upright.crop_box
    # The L's bar points right and its stem down: the top-left quadrant of the crop holds the corner.
    ys, xs = np.nonzero(turned.mask)
    corner = turned.mask[ys.min(), xs.min()]
    assert corner and not turned.mask[ys.max(), xs.max()]


@pytest.mark.parametrize("mode", ["L", "I;16", "P", "CMYK", "RGB"])
def test_image_modes(tmp_path, mode):
    rgb, mask = l_shape_photo(120, 90)
    grey = np.asarray(Image.fromarray(rgb).convert("L"))
    if mode == "L":
        img = Image.fromarray(grey)
    elif mode == "I;16":
        img = Image.fromarray(grey.astype(np.uint16) * 257)
    elif mode == "P":
        img = Image.fromarray(rgb).convert("P")
    elif mode == "CMYK":
        img = Image.fromarray(rgb).convert("CMYK")
    else:
        img = Image.fromarray(rgb)
    ext = ".jpg" if mode == "CMYK" else (".tif" if mode == "I;16" else ".png")
    photo = tmp_path / f"m{ext}"
    img.save(photo, **({"quality": 98} if ext == ".jpg" else {}))
    Image.fromarray(mask.astype(np.uint8) * 255).save(tmp_path / "m_mask.png")
    p = prepare(photo, tmp_path / "m_mask.png", preprocessing=PRE)
    expect = {"L": grey, "I;16": grey, "P": None, "CMYK": None, "RGB": None}[mode]
    inside = p.rgb[p.mask]
    if expect is not None:  # grey photos: three equal channels carrying the grey values
        assert (inside[:, 0] == inside[:, 1]).all() and (inside[:, 1] == inside[:, 2]).all()
        assert abs(int(np.median(inside[:, 0])) - int(np.median(grey[mask]))) <= 1
    else:
        assert np.median(inside[:, 0]) > 180 and np.median(inside[:, 2]) < 80  # the red object


def test_rgba_alpha_is_the_mask(tmp_path):
    rgb, mask = l_shape_photo(120, 90)
    rgba = np.dstack([rgb, np.where(mask, 255, 0).astype(np.uint8)])
    photo = tmp_path / "cut.png"
    Image.fromarray(rgba).save(photo)
    p = prepare(photo, None, preprocessing=PRE)
    assert p.mask_source == "alpha" and p.mask_bbox == mask_bbox(mask)
    assert prepare(photo, AUTO, preprocessing=PRE).mask_source == "alpha"  # auto prefers the alpha channel


def test_auto_mask_grabcut_finds_the_object(tmp_path):
    rgb, mask = l_shape_photo(200, 150)
    photo = tmp_path / "plain.png"
    Image.fromarray(rgb).save(photo)
    p = prepare(photo, AUTO, preprocessing=PRE)
    assert p.mask_source == "auto"
    x0, y0, x1, y1 = p.mask_bbox
    tx0, ty0, tx1, ty1 = mask_bbox(mask)
    assert max(abs(x0 - tx0), abs(y0 - ty0), abs(x1 - tx1), abs(y1 - ty1)) <= 3


def test_mask_problems_are_one_line_errors_naming_the_mask(tmp_path):
    rgb, mask = l_shape_photo(120, 90)
    photo = tmp_path / "p.png"
    Image.fromarray(rgb).save(photo)
    cases = {
        "empty.png": (np.zeros((90, 120), np.uint8), "mask is empty"),
        "full.png": (np.full((90, 120), 255, np.uint8), "mask covers the whole 120x90 image"),
        "small.png": (np.full((45, 60), 255, np.uint8), "mask is 60x45 but the photo p.png is 120x90"),
    }
    for name, (values, reason) in cases.items():
        path = tmp_path / name
        Image.fromarray(values).save(path)
        with pytest.raises(ImageFileError) as err:
            prepare(photo, path, preprocessing=PRE)
        assert str(err.value).startswith(f"{path}: {reason}"), str(err.value)
        assert "\n" not in str(err.value)
    with pytest.raises(ImageFileError, match="no mask: no mask file was found and the image has no alpha channel"):
        prepare(photo, None, preprocessing=PRE)


def test_focal_sources_and_exif(tmp_path):
    rgb, mask = l_shape_photo(160, 120)
    ex = Image.Exif()
    ex.get_ifd(0x8769)[0xA405] = 50  # FocalLengthIn35mmFilm
    photo = tmp_path / "f.jpg"
    Image.fromarray(rgb).save(photo, exif=ex, quality=95)
    m = tmp_path / "f_mask.png"
    Image.fromarray(mask.astype(np.uint8) * 255).save(m)
    diag = np.hypot(160, 120) / np.hypot(36, 24)
    cases = [
        (FocalOptions(focal_px=321.0), "pixels", 321.0),
        (FocalOptions(focal_mm=8.0, sensor_mm=6.4), "mm+sensor", 8.0 * 160 / 6.4),
        (FocalOptions(), "exif:35mm", 50 * diag),
        (FocalOptions(fov_deg=90.0), "exif:35mm", 50 * diag),  # EXIF outranks --fov
    ]
    for opts, source, f in cases:
        p = prepare(photo, m, opts, PRE)
        assert p.focal.source == source and p.K_full.fx == pytest.approx(f, rel=1e-12)
        assert p.K.fx == pytest.approx(f * 32 / p.crop_box[2], rel=1e-12)
    plain = tmp_path / "plain.png"
    Image.fromarray(rgb).save(plain)
    assert prepare(plain, m, FocalOptions(fov_deg=90.0), PRE).K_full.fx == pytest.approx(80.0)
    assert prepare(plain, m, None, PRE).focal.source == "default"
    with pytest.raises(ValueError, match="focal_mm and sensor_mm must be given together"):
        FocalOptions(focal_mm=8.0).validate()
    with pytest.raises(ValueError, match="focal_px must be finite and > 0"):
        FocalOptions(focal_px=-1.0).validate()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads VmHWM from /proc/self/status")
def test_huge_photo_memory_is_bounded(tmp_path):
    """An 8000 x 6000 JPEG with an 8000 x 6000 mask: the peak RSS growth of prepare() stays far
    below what a full-size float decode would take (8000 * 6000 * 3 * 4 bytes = 576 MB)."""
    photo, mask_path = tmp_path / "huge.jpg", tmp_path / "huge_mask.png"
    from PIL import ImageDraw

    img = Image.new("RGB", (8000, 6000), (30, 60, 200))
    m = Image.new("L", (8000, 6000), 0)
    for d, fill in ((ImageDraw.Draw(img), (230, 40, 30)), (ImageDraw.Draw(m), 255)):
        d.rectangle((2000, 1500, 5999, 1999), fill=fill)
        d.rectangle((2000, 1500, 2499, 4499), fill=fill)
    img.save(photo, quality=85)
    m.save(mask_path)
    del img, m
    # A fresh process, and its own high-water mark (VmHWM): ru_maxrss would carry this test
    # process's peak over the fork.
    code = textwrap.dedent(
        f"""
        import json
        from pc_from_image.preprocess.prepare import prepare, Preprocessing
        def peak_kb():
            return int(open("/proc/self/status").read().split("VmHWM:")[1].split()[0])
        pre = Preprocessing(128, (0.5, 0.5, 0.5), (0.25, 0.25, 0.25))
        before = peak_kb()
        p = prepare({str(photo)!r}, {str(mask_path)!r}, preprocessing=pre)
        after = peak_kb()
        print(json.dumps({{"growth_mb": (after - before) / 1024, "scale": p.working_scale, "box": p.crop_box,
                          "seconds": p.seconds, "inside": int(p.mask.sum())}}))
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout.strip().splitlines()[-1])
    print(report)
    assert report["scale"] == 8 and report["inside"] > 0
    assert report["box"] == list(square_crop_box((2000, 1500, 6000, 4500), 8000, 6000, DEFAULT_CROP_MARGIN))
    assert 40 < report["growth_mb"] < 600  # > 40: the 48 MB full-size mask is really in there
