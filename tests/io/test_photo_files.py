"""io.photo_files: which files are photos and which mask file goes with a photo, the one rule set
of `pcfi reconstruct FOLDER` (inference.inputs) and the folder data set (data.adapters.folder)."""

from __future__ import annotations

import pytest

from pc_from_image.io.photo_files import IMAGE_EXTENSIONS, find_photos, mask_file_for


def _touch(root, *names):
    for name in names:
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"")


def test_photos_are_image_suffixes_sorted_without_mask_files(tmp_path):
    _touch(tmp_path, "b.JPG", "a.png", "a_mask.png", "masks/a.png", "notes.txt", "sub/c.webp", "sub/masks/c.png", "sub/d.tiff")
    rel = [p.relative_to(tmp_path).as_posix() for p in find_photos(tmp_path)]
    assert rel == ["a.png", "b.JPG", "sub/c.webp", "sub/d.tiff"]
    assert [p.name for p in find_photos(tmp_path, recursive=False)] == ["a.png", "b.JPG"]
    assert ".jpg" in IMAGE_EXTENSIONS and ".webp" in IMAGE_EXTENSIONS


def test_a_missing_folder_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such folder"):
        find_photos(tmp_path / "nope")


def test_mask_file_masks_folder_first_then_suffix_else_none(tmp_path):
    _touch(tmp_path, "x.jpg", "x_mask.png", "y.jpg", "y_mask.png", "masks/y.png", "z.jpg")
    assert mask_file_for(tmp_path / "x.jpg") == tmp_path / "x_mask.png"
    assert mask_file_for(tmp_path / "y.jpg") == tmp_path / "masks" / "y.png"
    assert mask_file_for(tmp_path / "z.jpg") is None


def test_reconstruct_and_the_folder_data_set_share_these_functions():
    from pc_from_image.data.adapters import folder
    from pc_from_image.inference import inputs
    from pc_from_image.io import photo_files

    for name in ("find_photos", "mask_file_for", "IMAGE_EXTENSIONS"):
        assert getattr(inputs, name) is getattr(photo_files, name)
        assert getattr(folder, name) is getattr(photo_files, name)  # the old import path still works
