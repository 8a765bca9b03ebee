"""The run folder's config.json and log.jsonl are never left half-written (issue 14.6): a failed
write names the file and the reason, the log only ever holds complete lines."""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import pytest

from pc_from_image.io.errors import OutputFileError
from pc_from_image.training import run_folder
from pc_from_image.training.run_folder import JsonlLog, read_log, write_config

ENOSPC = OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def _lines(path: Path) -> list[dict]:
    data = path.read_bytes()
    assert data.endswith(b"\n"), "the log ends on a complete line"
    return [json.loads(line) for line in data.decode().splitlines()]


def _log_write_fails(monkeypatch, log: Path, plan: list) -> None:
    """os.write on the log's file follows ``plan`` per call: an int writes that many bytes (a short
    write), an exception writes half of the bytes asked for and raises; other files are untouched."""
    real_write = os.write

    def write(fd, data):
        if not plan or os.fstat(fd).st_ino != log.stat().st_ino:
            return real_write(fd, data)
        step = plan.pop(0)
        if isinstance(step, int):
            return real_write(fd, bytes(data[:step]))
        real_write(fd, bytes(data[: len(data) // 2]))
        raise step

    monkeypatch.setattr(run_folder.os, "write", write)


def test_a_full_disk_mid_record_leaves_only_complete_lines(tmp_path, monkeypatch):
    path = tmp_path / "log.jsonl"
    log = JsonlLog(path, enabled=True)
    log.write({"event": "start", "step": 0})
    _log_write_fails(monkeypatch, path, [ENOSPC])
    with pytest.raises(OutputFileError) as info:
        log.write({"event": "train", "step": 20, "loss": 0.5})
    assert str(info.value) == f"{path}: could not append to the run log (No space left on device); free space on its disk, then run again with --resume"
    assert [r["event"] for r in _lines(path)] == ["start"]  # the half record is cut off again
    log.write({"event": "train", "step": 40})  # space freed: the log goes on
    assert [(r["event"], r["step"]) for r in _lines(path)] == [("start", 0), ("train", 40)]


def test_a_short_write_is_finished_and_ctrl_c_mid_record_is_cut_off(tmp_path, monkeypatch):
    path = tmp_path / "log.jsonl"
    log = JsonlLog(path, enabled=True)
    log.write({"event": "start", "step": 0})
    _log_write_fails(monkeypatch, path, [7, 3])  # the kernel takes the line in three pieces
    log.write({"event": "train", "step": 1, "note": "x" * 100})
    _log_write_fails(monkeypatch, path, [KeyboardInterrupt()])
    with pytest.raises(KeyboardInterrupt):
        log.write({"event": "train", "step": 2})
    assert [r["step"] for r in _lines(path)] == [0, 1]


def test_a_partial_line_left_by_a_killed_run_is_skipped_then_cut_off(tmp_path):
    path = tmp_path / "log.jsonl"
    log = JsonlLog(path, enabled=True)
    log.write({"event": "start", "step": 0})
    with open(path, "ab") as f:
        f.write(b'{"event": "train", "lo')  # killed mid-write: nothing could clean up
    assert [r["event"] for r in read_log(path)] == ["start"]
    log.write({"event": "resume", "step": 0})
    assert [r["event"] for r in _lines(path)] == ["start", "resume"]


def test_a_whole_last_record_without_its_newline_is_kept(tmp_path):
    path = tmp_path / "log.jsonl"
    path.write_text('{"event": "start", "step": 0}\n{"event": "val", "step": 5}')  # written by other means
    assert [r["event"] for r in read_log(path)] == ["start", "val"]
    JsonlLog(path, enabled=True).write({"event": "resume", "step": 5})
    assert [r["event"] for r in _lines(path)] == ["start", "val", "resume"]
    (tmp_path / "bad.jsonl").write_text('{"event": "start"}\nnot json\n{"event": "end"}\n')
    with pytest.raises(json.JSONDecodeError):
        read_log(tmp_path / "bad.jsonl")  # only a cut-short last line is forgiven


def test_a_failed_config_write_names_the_run_folder_and_keeps_the_old_one(tmp_path, request):
    run = tmp_path / "run"
    run.mkdir()
    write_config(run / "config.json", {"train": {"steps": 1}})
    before = (run / "config.json").read_bytes()
    request.getfixturevalue("config_json_disk_full")  # armed only now: the first write above must succeed
    with pytest.raises(OutputFileError) as info:
        write_config(run / "config.json", {"train": {"steps": 2}})
    msg = str(info.value)
    assert msg == (f"{run / 'config.json'}: could not write the run's config (No space left on device); "
                   f"free space on the disk of the run folder {run} (or use another --out), then run again")
    assert (run / "config.json").read_bytes() == before
    assert sorted(p.name for p in run.iterdir()) == ["config.json"]
