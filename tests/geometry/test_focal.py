"""Focal-length rules, EXIF reading from real JPEGs written by Pillow, and resolve_focal's order."""

import math

import numpy as np
import pytest
from PIL import Image, TiffImagePlugin

from pc_from_image.geometry import (
    ExifFocalTags,
    FocalEstimate,
    Intrinsics,
    default_focal,
    focal_from_35mm,
    focal_from_focal_plane,
    focal_from_fov,
    focal_from_mm,
    pix3d_focal_px,
    read_exif_focal_tags,
    resolve_focal,
)

EXIF_IFD = 0x8769


def _jpeg(path, size, ifd0=None, exif_ifd=None):
    """Write a small JPEG with the given IFD0 / Exif-IFD tags (tag id -> value) through Pillow."""
    exif = Image.Exif()
    for k, v in (ifd0 or {}).items():
        exif[k] = v
    if exif_ifd:
        sub = exif.get_ifd(EXIF_IFD)
        for k, v in exif_ifd.items():
            sub[k] = v
    Image.new("RGB", size, (90, 120, 150)).save(path, exif=exif)
    return path


def _pair(est: FocalEstimate) -> tuple:
    return est.focal_px, est.source


def _rat(x: float) -> TiffImagePlugin.IFDRational:
    return TiffImagePlugin.IFDRational(int(round(x * 10000)), 10000)


def test_pixels_mm_pix3d():
    assert focal_from_mm(50.0, 36.0, 3600).focal_px == pytest.approx(5000.0)
    assert focal_from_mm(50.0, 36.0, 3600).source == "mm+sensor"
    # Pix3D: f_mm on a 32 mm sensor width.
    assert pix3d_focal_px(35.0, 640) == pytest.approx(35.0 * 640 / 32.0)


def test_35mm_rules():
    # 3:2: both rules are the 36 mm-width rule.
    for rule in ("diagonal", "long-side"):
        assert focal_from_35mm(50.0, 3000, 2000, rule).focal_px == pytest.approx(50.0 / 36.0 * 3000, rel=1e-12)
    # 4:3 (diagonal 5 units for a 4-unit width): diagonal rule = f35 / 43.267 * diag.
    f_diag = focal_from_35mm(26.0, 4000, 3000).focal_px
    assert f_diag == pytest.approx(26.0 * 5000.0 / math.sqrt(36.0**2 + 24.0**2), rel=1e-12)
    f_long = focal_from_35mm(26.0, 4000, 3000, "long-side").focal_px
    assert f_long == pytest.approx(26.0 / 36.0 * 4000, rel=1e-12)
    # Portrait is the same camera: the rules do not care about orientation.
    assert focal_from_35mm(26.0, 3000, 4000).focal_px == pytest.approx(f_diag, rel=1e-12)
    # The diagonal rule preserves the diagonal field of view of a 36x24 frame at f35.
    half_diag_fov = math.atan(math.hypot(4000, 3000) / 2 / f_diag)
    assert half_diag_fov == pytest.approx(math.atan(math.hypot(36, 24) / 2 / 26.0), rel=1e-12)


def test_fov_and_default():
    f = focal_from_fov(60.0, 640)
    assert f.source == "fov"
    assert Intrinsics.from_focal(f.focal_px, 640, 480).fov_x_deg() == pytest.approx(60.0, rel=1e-12)
    d = default_focal(640, 480)
    assert (d.focal_px, d.source) == (pytest.approx(768.0), "default")
    # 1.2 * long side <=> 2 atan(1 / 2.4) = 45.24 degrees along the long side, for any size.
    assert Intrinsics.from_focal(default_focal(480, 640).focal_px, 640, 480).fov_x_deg() == pytest.approx(
        math.degrees(2 * math.atan(1 / 2.4)), rel=1e-12
    )


def test_exif_35mm_jpeg(tmp_path):
    path = _jpeg(tmp_path / "a.jpg", (64, 48), exif_ifd={0xA405: 28, 0x920A: _rat(4.2)})
    tags = read_exif_focal_tags(path)
    assert tags.focal_35mm == 28 and tags.focal_mm == pytest.approx(4.2)
    with Image.open(path) as im:
        est = resolve_focal(64, 48, exif=im.getexif())
    assert est.source == "exif:35mm"
    with Image.open(path) as im:
        assert resolve_focal(64, 48, exif=im) == est
    assert est.focal_px == pytest.approx(28.0 * math.hypot(64, 48) / math.hypot(36, 24), rel=1e-12)


@pytest.mark.parametrize("unit, mm_per_unit", [(2, 25.4), (3, 10.0), (None, 25.4)])
def test_exif_focal_plane_jpeg(tmp_path, unit, mm_per_unit):
    # A camera with a 6.4 mm wide sensor recording 640 px: 100 px/mm.
    sensor_w, width, height, f_mm = 6.4, 640, 480, 5.0
    tags = {0x920A: _rat(f_mm), 0xA20E: _rat(width / sensor_w * mm_per_unit)}
    if unit is not None:
        tags[0xA210] = unit
    path = _jpeg(tmp_path / "b.jpg", (width, height), exif_ifd=tags)
    est = resolve_focal(width, height, exif=read_exif_focal_tags(path))
    assert est.source == "exif:focal-plane"
    assert est.focal_px == pytest.approx(f_mm * width / sensor_w, rel=1e-6)


def test_exif_focal_plane_rescaled_and_rotated(tmp_path):
    # Recorded 640x480 (PixelXDimension 640) at 500 px focal, then downscaled to 320x240.
    tags = {0x920A: _rat(5.0), 0xA20E: _rat(100.0), 0xA210: 4, 0xA002: 640, 0xA003: 480}
    path = _jpeg(tmp_path / "c.jpg", (320, 240), exif_ifd=tags)
    assert resolve_focal(320, 240, exif=read_exif_focal_tags(path)).focal_px == pytest.approx(250.0, rel=1e-9)
    # Same file marked Orientation 6 (rotate 90): the oriented image is 240 wide, 320 tall.
    path = _jpeg(tmp_path / "d.jpg", (320, 240), ifd0={0x0112: 6}, exif_ifd=tags)
    tags_read = read_exif_focal_tags(path)
    assert tags_read.orientation == 6
    assert resolve_focal(240, 320, exif=tags_read).focal_px == pytest.approx(250.0, rel=1e-9)


def test_exif_tags_in_ifd0_are_found():
    exif = Image.Exif()
    exif[0xA405] = 50
    assert resolve_focal(300, 200, exif=exif).focal_px == pytest.approx(50 / 36 * 300, rel=1e-12)


def test_exif_none_or_unusable_falls_back(tmp_path):
    plain = tmp_path / "plain.jpg"
    Image.new("RGB", (100, 80)).save(plain)
    assert read_exif_focal_tags(plain) == ExifFocalTags()
    assert _pair(resolve_focal(100, 80, exif=read_exif_focal_tags(plain))) == (120.0, "default")
    # FocalLengthIn35mmFilm = 0 means unknown; unit 1 has no length; FocalLength alone is not enough.
    for tags, name in (({0xA405: 0}, "zero35"), ({0x920A: _rat(5.0), 0xA20E: _rat(100.0), 0xA210: 1}, "unit1"),
                       ({0x920A: _rat(5.0)}, "only_f")):
        path = _jpeg(tmp_path / f"{name}.jpg", (100, 80), exif_ifd=tags)
        assert resolve_focal(100, 80, exif=read_exif_focal_tags(path)).source == "default"
        with_fov = resolve_focal(100, 80, fov_deg=90.0, exif=read_exif_focal_tags(path))
        assert _pair(with_fov) == (pytest.approx(50.0, rel=1e-12), "fov")


def test_precedence_order(tmp_path):
    tags = {0xA405: 36, 0x920A: _rat(5.0), 0xA20E: _rat(100.0), 0xA210: 4}
    exif = read_exif_focal_tags(_jpeg(tmp_path / "e.jpg", (300, 200), exif_ifd=tags))
    kw = dict(focal_px=111.0, focal_mm=10.0, sensor_mm=20.0, fov_deg=90.0, exif=exif)
    assert _pair(resolve_focal(300, 200, **kw)) == (111.0, "pixels")
    del kw["focal_px"]
    assert _pair(resolve_focal(300, 200, **kw)) == (150.0, "mm+sensor")
    del kw["focal_mm"], kw["sensor_mm"]
    assert _pair(resolve_focal(300, 200, **kw)) == (pytest.approx(300.0, rel=1e-12), "exif:35mm")
    kw["exif"] = ExifFocalTags(focal_mm=5.0, focal_plane_x_res=100.0, focal_plane_unit=4)
    assert _pair(resolve_focal(300, 200, **kw)) == (pytest.approx(500.0, rel=1e-12), "exif:focal-plane")
    kw["exif"] = None
    assert _pair(resolve_focal(300, 200, **kw)) == (pytest.approx(150.0, rel=1e-12), "fov")
    del kw["fov_deg"]
    assert _pair(resolve_focal(300, 200, **kw)) == (360.0, "default")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(focal_px=-1.0), "focal_px"),
        (dict(focal_px=float("nan")), "focal_px"),
        (dict(focal_mm=50.0), "together"),
        (dict(sensor_mm=36.0), "together"),
        (dict(focal_mm=50.0, sensor_mm=0.0), "sensor_mm"),
        (dict(fov_deg=180.0), "fov_deg"),
        (dict(fov_deg=0.0), "fov_deg"),
        (dict(focal_px=100.0, fov_deg=-5.0), "fov_deg"),  # validated even when px wins
        (dict(exif=42), "exif"),
        (dict(width=0), "width"),
        (dict(height=2.5), "height"),
    ],
)
def test_bad_inputs_raise(kwargs, match):
    args = dict(width=64, height=48)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        resolve_focal(**args)


def test_bad_rule_and_unit_raise():
    with pytest.raises(ValueError, match="rule"):
        focal_from_35mm(50.0, 10, 10, rule="width")
    with pytest.raises(ValueError, match="FocalPlaneResolutionUnit 1"):
        focal_from_focal_plane(5.0, 100.0, 1, 10, 10)
    with pytest.raises(ValueError, match="source"):
        FocalEstimate(1.0, "guess")
    with pytest.raises(ValueError, match="image"):
        read_exif_focal_tags(np.zeros((2, 2)))
