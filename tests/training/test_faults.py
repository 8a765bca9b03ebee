"""`pcfi train` faults end in one line naming the file and the reason, exit code 2, no traceback;
the last good checkpoint stays loadable and the run resumes from it (issue 14.6)."""

from __future__ import annotations

import errno
import json
import os
import shutil

import pytest
import torch
from typer.testing import CliRunner

from pc_from_image.cli.app import app
from pc_from_image.data.format import read_manifest
from pc_from_image.training import run_folder
from pc_from_image.training.checkpoint import load_checkpoint


def _sets(overrides: dict) -> list[str]:
    return [a for k, v in overrides.items() for a in ("--set", f"{k}={json.dumps(v)}")]


def _train(data, out, overrides, steps: int, *extra: str):
    args = ["train", "--stage", "joint", "--data", str(data), "--out", str(out), "--steps", str(steps), "--batch-size", "2",
            "--eval-every", "0", "--no-progress", *_sets(overrides), *extra]
    return CliRunner().invoke(app, args, catch_exceptions=False)


def _one_error_line(res) -> str:
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert res.exit_code == 2, res.output
    assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    assert "Traceback" not in res.output
    return lines[0]


@pytest.fixture
def data(tiny_data, tmp_path):
    """A copy of the tiny data set that a test may damage."""
    return shutil.copytree(tiny_data, tmp_path / "data")


def _train_object(data) -> os.PathLike:
    entry = next(e for e in read_manifest(data)["objects"] if e["split"] == "train")
    return data / entry["file"]


def test_a_truncated_object_file_is_one_line_before_any_step(data, tiny_overrides, tmp_path):
    victim = _train_object(data)
    victim.write_bytes(victim.read_bytes()[: victim.stat().st_size // 2])  # an interrupted copy
    line = _one_error_line(_train(data, tmp_path / "run", tiny_overrides, 2))
    assert line.startswith(f"error: {victim}: not a readable object file (truncated or corrupt: BadZipFile")
    assert "run the same `pcfi synth` / `pcfi render` command again" in line
    assert not (tmp_path / "run" / "last.pt").exists()


@pytest.mark.parametrize("workers", [0, 1])
def test_a_corrupt_object_file_mid_run_keeps_the_last_checkpoint(data, tiny_overrides, tmp_path, workers):
    """Read lazily (--preload lazy), the damaged file fails inside the loop, in this process or in a
    DataLoader worker: the same one line, and last.pt of the run before still loads and resumes."""
    run = tmp_path / "run"
    assert _train(data, run, tiny_overrides, 2).exit_code == 0
    victim = _train_object(data)
    good = victim.read_bytes()
    victim.write_bytes(good[:300] + bytes(b ^ 0xFF for b in good[300:]))  # bit rot after the zip header
    res = _train(data, run, tiny_overrides, 8, "--resume", "--preload", "lazy", "--num-workers", str(workers))
    line = _one_error_line(res)
    assert line.startswith(f"error: {victim}: not a readable object file (truncated or corrupt: ")
    assert load_checkpoint(run / "last.pt")["step"] == 2
    victim.write_bytes(good)  # restored: the run continues from the checkpoint it kept
    assert _train(data, run, tiny_overrides, 3, "--resume").exit_code == 0
    assert load_checkpoint(run / "last.pt")["step"] == 3


def _disk_full_on(name: str, monkeypatch) -> None:
    """torch.save writes part of the file, then fails as a full disk does, for checkpoint ``name``."""
    real_save = torch.save

    def save(obj, f, *args, **kwargs):
        if not os.path.basename(str(f)).startswith(f".{name}."):
            return real_save(obj, f, *args, **kwargs)
        with open(f, "wb") as fh:
            fh.write(b"PK\x03\x04 half a checkpoint")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(torch, "save", save)


def test_a_full_disk_when_writing_last_pt_is_one_line_and_last_pt_stays(data, tiny_overrides, tmp_path, monkeypatch):
    run = tmp_path / "run"
    assert _train(data, run, tiny_overrides, 2).exit_code == 0
    before = (run / "last.pt").read_bytes()
    _disk_full_on("last.pt", monkeypatch)
    line = _one_error_line(_train(data, run, tiny_overrides, 4, "--resume"))
    assert line.startswith(f"error: {run / 'last.pt'}: could not write the checkpoint (No space left on device); free space on the disk of {run}")
    assert "last.pt there before is unchanged" in line
    assert (run / "last.pt").read_bytes() == before and load_checkpoint(run / "last.pt")["step"] == 2
    assert not [p.name for p in run.iterdir() if p.name.startswith(".")], "no temporary file is left behind"
    monkeypatch.undo()
    assert _train(data, run, tiny_overrides, 4, "--resume").exit_code == 0
    assert load_checkpoint(run / "last.pt")["step"] == 4


def test_torchs_own_write_failure_is_reported_the_same_way(data, tiny_overrides, tmp_path, monkeypatch):
    """A real full disk makes torch's zip writer raise a RuntimeError, not an OSError."""

    def save(obj, f, *args, **kwargs):
        raise RuntimeError("[enforce fail at inline_container.cc:595] . PytorchStreamWriter failed writing file data/3: file write failed")

    monkeypatch.setattr(torch, "save", save)
    line = _one_error_line(_train(data, tmp_path / "run", tiny_overrides, 1))
    # The end-of-run validation writes best.pt first, and that is the file that fails.
    assert line.startswith(f"error: {tmp_path / 'run' / 'best.pt'}: could not write the checkpoint (file write failed: is the disk full?)")
    assert line.endswith("no best.pt was written")


def test_a_full_disk_when_appending_to_the_log_names_the_log(data, tiny_overrides, tmp_path, monkeypatch):
    def full(path, mode="r", *args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(run_folder, "open", full, raising=False)
    line = _one_error_line(_train(data, tmp_path / "run", tiny_overrides, 1))
    assert line == f"error: {tmp_path / 'run' / 'log.jsonl'}: could not append to the run log (No space left on device); free space on its disk, then run again with --resume"


def _hidden(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_export_on_a_full_disk_is_one_line_and_leaves_no_file(data, tiny_overrides, tmp_path, monkeypatch):
    run = tmp_path / "run"
    assert _train(data, run, tiny_overrides, 1).exit_code == 0
    out = tmp_path / "release"
    out.mkdir()
    kept = out / "w.pt"
    assert CliRunner().invoke(app, ["export", str(run / "last.pt"), "--out", str(kept)]).exit_code == 0
    before = kept.read_bytes()
    for name in ("w.pt", "new.pt"):
        _disk_full_on(name, monkeypatch)
        res = CliRunner().invoke(app, ["export", str(run / "last.pt"), "--out", str(out / name)], catch_exceptions=False)
        line = _one_error_line(res)
        assert line.startswith(f"error: {out / name}: could not write the checkpoint (No space left on device); free space on the disk of {out}")
        assert line.endswith("w.pt there before is unchanged" if name == "w.pt" else "no new.pt was written")
        monkeypatch.undo()
    assert sorted(p.name for p in out.iterdir()) == ["w.pt"], "no new.pt, no temporary file"
    assert kept.read_bytes() == before and load_checkpoint(kept)["release"]["dtype"] == "float16"
    missing = tmp_path / "no-such-folder" / "w.pt"
    line = _one_error_line(CliRunner().invoke(app, ["export", str(run / "last.pt"), "--out", str(missing)]))
    assert line == f"error: {missing}: could not write the checkpoint (No such file or directory); create the folder {missing.parent} first (or write elsewhere); no w.pt was written"


def test_a_full_disk_when_writing_config_json_names_the_run_folder(data, tiny_overrides, tmp_path, config_json_disk_full):
    run = tmp_path / "run"
    line = _one_error_line(_train(data, run, tiny_overrides, 1))
    assert line == (f"error: {run / 'config.json'}: could not write the run's config (No space left on device); "
                    f"free space on the disk of the run folder {run} (or use another --out), then run again")
    assert not (run / "config.json").exists() and _hidden(run) == []


def test_a_full_disk_mid_log_record_leaves_complete_lines_and_the_run_resumes(data, tiny_overrides, tmp_path, monkeypatch):
    """ENOSPC after half a record's bytes: one line naming log.jsonl, the half line cut off again,
    and --resume appends to a log that still parses line by line."""
    run = tmp_path / "run"
    assert _train(data, run, tiny_overrides, 2).exit_code == 0
    log = run / "log.jsonl"
    n_before = len(log.read_text().splitlines())
    real_write = os.write

    def write(fd, chunk):
        if os.fstat(fd).st_ino != log.stat().st_ino:
            return real_write(fd, chunk)
        real_write(fd, bytes(chunk[: len(chunk) // 2]))
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(run_folder.os, "write", write)
    line = _one_error_line(_train(data, run, tiny_overrides, 4, "--resume"))
    assert line == f"error: {log}: could not append to the run log (No space left on device); free space on its disk, then run again with --resume"
    assert log.read_bytes().endswith(b"\n") and len(log.read_text().splitlines()) == n_before
    monkeypatch.undo()
    assert _train(data, run, tiny_overrides, 4, "--resume").exit_code == 0
    records = [json.loads(line) for line in log.read_text().splitlines()]
    assert records[-1]["event"] == "end" and load_checkpoint(run / "last.pt")["step"] == 4
