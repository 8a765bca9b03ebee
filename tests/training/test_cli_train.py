"""`pcfi train` end to end through the Typer app: every stage, the stage chain, one-line errors."""

from __future__ import annotations

import json

import pytest
import torch
from typer.testing import CliRunner

from pc_from_image.cli.app import app


def _sets(overrides: dict) -> list[str]:
    return [a for k, v in overrides.items() for a in ("--set", f"{k}={json.dumps(v)}")]


def _train(args: list[str]):
    return CliRunner().invoke(app, ["train", *args], catch_exceptions=False)


@pytest.fixture(scope="module")
def chain(tiny_data, tiny_overrides, tmp_path_factory):
    """depth -> completion -> joint, each initialised from the previous stage's last.pt."""
    root = tmp_path_factory.mktemp("cli")
    base = ["--data", str(tiny_data), "--steps", "2", "--batch-size", "2", "--eval-every", "1", "--log-every", "1",
            "--no-progress", *_sets(tiny_overrides)]
    results = {}
    previous = None
    for stage in ("depth", "completion", "joint"):
        extra = ["--init-from", str(root / previous / "last.pt")] if previous else []
        results[stage] = _train(["--stage", stage, "--out", str(root / stage), *base, *extra])
        previous = stage
    for stage in ("psgn", "pcn"):
        # psgn also exercises bf16 autocast and the wall-clock checkpoint timer (every step here).
        # pcn names its data set synth:DIR (the later --data wins): the prefixed form trains like the bare folder.
        extra = ["--init-from", str(root / "depth" / "last.pt"), "--data", f"synth:{tiny_data}"] if stage == "pcn" else ["--amp", "--checkpoint-every-s", "1e-9"]
        results[stage] = _train(["--stage", stage, "--out", str(root / stage), *base, *extra])
    return root, results


@pytest.mark.parametrize("stage", ["depth", "completion", "joint", "psgn", "pcn"])
def test_each_stage_writes_checkpoint_and_log(chain, stage):
    root, results = chain
    res = results[stage]
    assert res.exit_code == 0, res.output
    run = root / stage
    ckpt = torch.load(run / "last.pt", weights_only=True)
    assert ckpt["stage"] == stage and ckpt["step"] == 2
    assert (run / "best.pt").is_file() and json.loads((run / "config.json").read_text())["train"]["stage"] == stage
    log = [json.loads(line) for line in (run / "log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log if r["event"] == "train"] == [1, 2]
    vals = [r for r in log if r["event"] == "val"]
    assert [r["step"] for r in vals] == [1, 2] and all(r["items"] == 2 for r in vals)
    terms = set(vals[0]["metrics"]) - {"total"}
    expect = {
        "depth": {"depth", "center"},
        "completion": {"chamfer", "keypoint_chamfer", "delta", "confidence"},
        "joint": {"depth", "center", "chamfer", "keypoint_chamfer", "delta", "confidence", "partial_to_full", "projection"},
        "psgn": {"chamfer"},
        "pcn": {"chamfer", "keypoint_chamfer"},
    }[stage]
    assert terms == expect
    assert all(all(v == v and abs(v) < float("inf") for v in r["metrics"].values()) for r in vals)
    assert f"{stage}: step 2 ->" in res.output


def test_stages_chain_through_init_from(chain):
    root, _ = chain
    depth = torch.load(root / "depth" / "last.pt", weights_only=True)["model"]
    completion = torch.load(root / "completion" / "last.pt", weights_only=True)["model"]
    pcn = torch.load(root / "pcn" / "last.pt", weights_only=True)
    # The completion stage started from the depth stage and trains only the completion network.
    for k, v in depth.items():
        if k.startswith("depth_net.") and v.is_floating_point():
            assert torch.equal(completion[k], v), k
    assert any(not torch.equal(completion[k], v) for k, v in depth.items() if k.startswith("completion."))
    # The joint stage started from the completion stage and moved every part.
    log = [json.loads(line) for line in (root / "joint" / "log.jsonl").read_text().splitlines()]
    assert log[0]["init_from"]["loaded"] == ["depth_net", "depth_net.center_head", "completion"] and log[0]["init_from"]["stage"] == "completion"
    # pcn from a grid depth checkpoint: the depth network is taken over, the PCN completion is fresh.
    plog = [json.loads(line) for line in (root / "pcn" / "log.jsonl").read_text().splitlines()]
    assert plog[0]["init_from"]["loaded"] == ["depth_net", "depth_net.center_head"] and plog[0]["init_from"]["fresh"] == ["completion"]
    assert pcn["config"]["model"]["completion_kind"] == "pcn"
    assert all(torch.equal(pcn["model"][k], v) for k, v in depth.items() if k.startswith("depth_net."))


def test_cli_errors_are_one_line(tiny_data, tmp_path):
    runner = CliRunner()
    cases = [
        (["--stage", "fit"], "stage must be one of"),
        (["--set", "depth.widht=1"], "depth has no field 'widht'"),
        (["--weight", "chamfer"], "--weight: expected KEY=VALUE"),
        (["--resume"], "--resume was given but the run folder has no last.pt"),
        (["--init-from", str(tmp_path / "missing.pt")], "missing.pt: no such checkpoint file"),
        (["--data", "pix3d:somewhere"], "--data pix3d:somewhere: this command takes DIR or synth:DIR"),
    ]
    for extra, message in cases:
        res = runner.invoke(app, ["train", "--data", str(tiny_data), "--out", str(tmp_path / "r"), "--no-progress", *extra])
        assert res.exit_code == 2, (extra, res.output)
        lines = [line for line in res.output.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], (extra, res.output)


def test_amp_and_periodic_checkpoints(chain):
    root, _ = chain
    ckpt = torch.load(root / "psgn" / "last.pt", weights_only=True)
    assert ckpt["config"]["train"]["amp"] is True and ckpt["scaler"] is None  # bf16 on the CPU: no GradScaler

    def last_saves(stage):
        log = [json.loads(line) for line in (root / stage / "log.jsonl").read_text().splitlines()]
        return [r["step"] for r in log if r["event"] == "checkpoint" and r["file"] == "last.pt"]

    assert last_saves("psgn") == [1, 2]  # the timer fired after step 1; the end writes step 2
    assert last_saves("depth") == [2]  # default 300 s: only the final write


def test_init_from_twice_takes_each_network_from_the_stage_that_trained_it(chain, tiny_data, tiny_overrides, tmp_path):
    """depth and completion trained apart (completion from scratch), then combined for the joint stage."""
    root, _ = chain
    base = ["--data", str(tiny_data), "--steps", "2", "--batch-size", "2", "--eval-every", "0", "--log-every", "1",
            "--no-progress", *_sets(tiny_overrides)]
    _train(["--stage", "completion", "--out", str(tmp_path / "solo"), *base])
    _train(["--stage", "joint", "--out", str(tmp_path / "joint"), *base, "--steps", "1",
            "--init-from", str(root / "depth" / "last.pt"), "--init-from", str(tmp_path / "solo" / "last.pt")])
    log = [json.loads(line) for line in (tmp_path / "joint" / "log.jsonl").read_text().splitlines()]
    first, second = log[0]["init_from"]
    assert first["loaded"] == ["depth_net", "depth_net.center_head"] and second["loaded"] == ["completion"]
    # Before its one step the joint model was exactly depth's depth_net + solo's completion:
    # verify through the reported sources rather than the (already updated) weights.
    assert first["stage"] == "depth" and second["stage"] == "completion"
    depth = torch.load(root / "depth" / "last.pt", weights_only=True)["model"]
    solo = torch.load(tmp_path / "solo" / "last.pt", weights_only=True)["model"]
    # the solo completion run's depth_net is random, not the trained one: the rule must have skipped it
    assert any(not torch.equal(solo[k], v) for k, v in depth.items() if k.startswith("depth_net.") and v.is_floating_point())


def test_sigterm_stops_after_the_step_with_last_pt_saved_and_the_run_resumes(tiny_data, tiny_overrides, tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    args = [sys.executable, "-m", "pc_from_image", "train", "--stage", "depth", "--data", str(tiny_data), "--out", str(out),
            "--batch-size", "2", "--eval-every", "0", "--log-every", "1", "--checkpoint-every-s", "1e6", "--no-progress",
            *_sets(tiny_overrides)]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen([*args, "--steps", "100000"], env=env, stderr=subprocess.PIPE, text=True)
    log = out / "log.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (log.is_file() and '"event": "train"' in log.read_text()):
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    records = [json.loads(line) for line in log.read_text().splitlines()]
    end = records[-1]
    assert end["event"] == "end" and end["stopped"].startswith("SIGTERM") and "stopped by SIGTERM" in err
    ckpt = torch.load(out / "last.pt", weights_only=True)
    assert 0 < ckpt["step"] == end["step"] < 100000  # the periodic timer never fired: this is the SIGTERM save
    res = subprocess.run([*args, "--steps", str(ckpt["step"] + 2), "--resume"], env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert torch.load(out / "last.pt", weights_only=True)["step"] == ckpt["step"] + 2
