"""Two gloo processes on localhost: DDP keeps the ranks' parameters identical, rank 0 alone writes."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import torch.multiprocessing as mp


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _worker(rank: int, world: int, port: int, data: str, out: str, overrides: dict) -> None:
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port), WORLD_SIZE=str(world), RANK=str(rank), LOCAL_RANK=str(rank))
    torch.set_num_threads(1)
    from pc_from_image.training.config import TrainConfig
    from pc_from_image.training.loop import train

    cfg = TrainConfig(stage="joint", data=data, out=out, overrides=overrides, steps=2, batch_size=1, lr=1e-3, device="cpu", progress=False)
    result = train(cfg)
    assert result.world_size == world and result.rank == rank
    params = {k: v.detach().clone() for k, v in result.model.named_parameters()}
    torch.save(params, Path(out).parent / f"params{rank}.pt")


def test_two_gloo_ranks_keep_identical_parameters(tiny_data, tiny_overrides, tmp_path):
    out = tmp_path / "run"
    mp.spawn(_worker, args=(2, _free_port(), str(tiny_data), str(out), tiny_overrides), nprocs=2, join=True)
    p0 = torch.load(tmp_path / "params0.pt", weights_only=True)
    p1 = torch.load(tmp_path / "params1.pt", weights_only=True)
    assert set(p0) == set(p1) and len(p0) > 10
    for name in p0:
        assert torch.equal(p0[name], p1[name]), name
    # The two ranks trained on different views (DistributedSampler shards), so without gradient
    # all-reduce they would have drifted apart; and the parameters did move from the initial ones.
    ckpt = torch.load(out / "last.pt", weights_only=True)
    assert ckpt["world_size"] == 2 and ckpt["step"] == 2
    for name in p0:
        assert torch.equal(ckpt["model"][name], p0[name]), name
    from pc_from_image.training.checkpoint import build_model
    from pc_from_image.training.config import TrainConfig
    from pc_from_image.training.rng import seed_everything
    from pc_from_image.training.stages import model_config_for

    seed_everything(0)
    init = build_model("pipeline", model_config_for(TrainConfig(data="d", out="o", overrides=tiny_overrides)))
    moved = [n for n, p in init.named_parameters() if not torch.equal(p, p0[n])]
    assert len(moved) > len(p0) // 2
    log = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()]
    assert [r["event"] for r in log].count("start") == 1  # only rank 0 writes the log
    assert log[0]["world_size"] == 2 and log[0]["train_views"] == 6


def test_torchrun_entry_point(tiny_data, tiny_overrides, tmp_path):
    torchrun = Path(sys.executable).parent / "torchrun"
    if not torchrun.exists():
        pytest.skip("torchrun is not installed beside this python")
    sets = [a for k, v in tiny_overrides.items() for a in ("--set", f"{k}={json.dumps(v)}")]
    cmd = [str(torchrun), "--nproc_per_node=2", "--master_port", str(_free_port()), "-m", "pc_from_image", "train",
           "--stage", "psgn", "--data", str(tiny_data), "--out", str(tmp_path / "run"), "--steps", "2", "--batch-size", "1",
           "--device", "cpu", "--no-progress", *sets]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 0, done.stderr[-3000:]
    ckpt = torch.load(tmp_path / "run" / "last.pt", weights_only=True)
    assert ckpt["world_size"] == 2 and ckpt["step"] == 2 and ckpt["model_kind"] == "psgn"
    assert done.stderr.count("psgn: step 2 ->") == 1  # the summary line comes from rank 0 only
