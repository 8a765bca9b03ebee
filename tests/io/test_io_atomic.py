"""Atomic writes: success renames, failure leaves neither a file nor a temporary."""

import os

import pytest

from pc_from_image.io.atomic import TEMP_MARKER, atomic_path, atomic_write_bytes, atomic_write_text


def test_success_writes_and_leaves_no_temp(tmp_path):
    target = tmp_path / "out.bin"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path
        assert tmp.suffix == ".bin"  # writers that sniff the suffix still work
        assert not target.exists()  # nothing under the final name while writing
        tmp.write_bytes(b"abc")
    assert target.read_bytes() == b"abc"
    assert os.listdir(tmp_path) == ["out.bin"]


def test_failure_leaves_nothing(tmp_path):
    target = tmp_path / "out.bin"
    with pytest.raises(RuntimeError, match="boom"):
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"half")
            raise RuntimeError("boom")
    assert os.listdir(tmp_path) == []


def test_failure_keeps_existing_file(tmp_path):
    target = tmp_path / "out.txt"
    atomic_write_text(target, "old")
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(target) as tmp:
            tmp.write_text("new, half written")
            raise KeyboardInterrupt
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["out.txt"]


def test_overwrite_and_mode(tmp_path):
    target = tmp_path / "x.dat"
    atomic_write_bytes(target, b"1")
    atomic_write_bytes(target, b"22")
    assert target.read_bytes() == b"22"
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's 0o600


def test_temp_name_is_marked(tmp_path):
    with atomic_path(tmp_path / "a.png") as tmp:
        assert tmp.name.startswith(".a.png.") and tmp.name.endswith(TEMP_MARKER + ".png")


def test_missing_parent_and_directory_target(tmp_path):
    with pytest.raises(FileNotFoundError):
        atomic_write_bytes(tmp_path / "nope" / "a.bin", b"")
    with pytest.raises(IsADirectoryError):
        atomic_write_bytes(tmp_path, b"")


def test_durability_switches_fsync_per_block_and_restores_it(tmp_path, monkeypatch):
    from pc_from_image.io import atomic

    synced: list[str] = []
    real_fsync = os.fsync
    monkeypatch.setattr(atomic.os, "fsync", lambda fd: (synced.append(fd), real_fsync(fd)))
    atomic_write_bytes(tmp_path / "a.bin", b"1")
    assert len(synced) == 2  # the file, then its directory
    with atomic.durability(False):
        atomic_write_bytes(tmp_path / "b.bin", b"2")
        with atomic.durability(True):
            atomic_write_bytes(tmp_path / "c.bin", b"3")
        atomic_write_bytes(tmp_path / "d.bin", b"4")
    assert len(synced) == 4  # only c.bin was flushed inside the block
    atomic_write_bytes(tmp_path / "e.bin", b"5")
    assert len(synced) == 6  # the default is back after the block
    assert sorted(os.listdir(tmp_path)) == ["a.bin", "b.bin", "c.bin", "d.bin", "e.bin"]
    assert (tmp_path / "d.bin").read_bytes() == b"4"
