"""Camera redraws: a view whose silhouette is (nearly) empty gets a new camera; kept views stay as they were."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

from pc_from_image.data.cameras import CameraConfig
from pc_from_image.data.config import SynthConfig
from pc_from_image.data.synth import render_object, render_with_redraws


def _fake_render(pixels: dict):
    """Cameras are ints; the rendered view's mask has pixels[camera] True pixels."""
    calls = []

    def render(cam):
        calls.append(cam)
        mask = np.zeros(100, bool)
        mask[: pixels[cam]] = True
        return SimpleNamespace(mask=mask)

    return render, calls


def _drawer(cams):
    it = iter(cams)
    return lambda: next(it)


def test_redraws_stop_at_the_first_view_with_enough_pixels():
    render, calls = _fake_render({0: 3, 1: 10, 2: 25, 3: 90})
    cam, out = render_with_redraws(render, 0, _drawer([1, 2, 3]), min_pixels=20, redraws=5)
    assert cam == 2 and out.mask.sum() == 25 and calls == [0, 1, 2]


def test_redraws_keep_the_largest_silhouette_when_none_is_enough():
    render, calls = _fake_render({0: 3, 1: 10, 2: 7, 3: 10})
    cam, out = render_with_redraws(render, 0, _drawer([1, 2, 3]), min_pixels=20, redraws=3)
    assert cam == 1 and out.mask.sum() == 10 and calls == [0, 1, 2, 3]


def test_no_redraw_when_the_view_is_good_or_redraws_are_off():
    render, calls = _fake_render({0: 30, 1: 99})
    assert render_with_redraws(render, 0, _drawer([1]), min_pixels=20, redraws=5)[0] == 0
    render, calls = _fake_render({0: 0, 1: 99})
    assert render_with_redraws(render, 0, _drawer([1]), min_pixels=0, redraws=5)[0] == 0
    assert render_with_redraws(render, 0, _drawer([1]), min_pixels=20, redraws=0)[0] == 0


def _plate(category, index, seed):
    # A zero-thickness square facing +z: seen from azimuth ~90 (edge-on) it has (almost) no pixels.
    v = np.array([[-0.7, -0.7, 0.0], [0.7, -0.7, 0.0], [0.7, 0.7, 0.0], [-0.7, 0.7, 0.0]])
    mesh = trimesh.Trimesh(v, [[0, 1, 2], [0, 2, 3]], process=False)
    return SimpleNamespace(mesh=mesh, part_ids=np.zeros(2, int), part_names=["plate"], variant={})


def test_thin_plate_views_get_new_cameras_and_the_others_stay_byte_identical():
    camera = CameraConfig(views=12, azimuth_range_deg=(84.0, 96.0), stratified_azimuth=False, elevation_range_deg=(0.0, 0.0))
    base = SynthConfig(size=32, objects_per_category=1, camera=dataclasses.replace(camera, min_mask_pixels=0))
    fixed = SynthConfig(size=32, objects_per_category=1, camera=camera)
    off = render_object("plate", 0, base, _plate)
    on = render_object("plate", 0, fixed, _plate)
    before = off.mask.sum(axis=(1, 2))
    after = on.mask.sum(axis=(1, 2))
    thin = before < camera.min_mask_pixels
    assert thin.any() and not thin.all()  # the case exists in this draw
    assert (after >= camera.min_mask_pixels).all()
    for i in np.flatnonzero(~thin):
        assert np.array_equal(off.rgb[i], on.rgb[i]) and np.array_equal(off.K[i], on.K[i]) and np.array_equal(off.R[i], on.R[i])
    for i in np.flatnonzero(thin):
        # A new camera from the same ranges, stored with its view.
        assert not np.array_equal(off.R[i], on.R[i])
        assert 84.0 <= on.view_params[i, 0] <= 96.0
    assert np.array_equal(off.points, on.points)


def test_old_manifests_read_as_no_redraws_and_bad_values_are_refused():
    d = SynthConfig().to_dict()
    del d["camera"]["min_mask_pixels"]
    assert SynthConfig.from_dict(d).camera.min_mask_pixels == 0
    assert SynthConfig.from_dict(SynthConfig().to_dict()).camera.min_mask_pixels == 20
    with pytest.raises(ValueError, match="min_mask_pixels"):
        CameraConfig(min_mask_pixels=-1)
