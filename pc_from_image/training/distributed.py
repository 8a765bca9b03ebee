"""torch.distributed set-up for training under torchrun (env:// rendezvous).

WORLD_SIZE > 1 in the environment means torchrun (or any launcher that sets RANK, WORLD_SIZE,
LOCAL_RANK, MASTER_ADDR, MASTER_PORT) started us: one process per device, gloo on the CPU,
NCCL on CUDA. Otherwise training runs in this single process.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch
import torch.distributed as dist

from pc_from_image.devices import resolve_device


@dataclass
class DistContext:
    """Where this process sits in the job."""

    world_size: int  # processes in the job (1 = not distributed)
    rank: int  # this process's global rank; rank 0 writes checkpoints and logs
    local_rank: int  # rank on this node (picks the CUDA device)
    device: torch.device  # the device this process trains on
    owns_group: bool  # True when this module created the process group (and tears it down)

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world_size > 1


def _env_int(name: str, default: int) -> int:
    value = os.environ.get(name)
    if value is None or value == "":
        return default
    try:
        return int(value)
    except ValueError:
        raise ValueError(f"environment variable {name} must be an integer, got {value!r}") from None


def setup_distributed(preference: str) -> DistContext:
    """Join the torchrun job if there is one (init_process_group) and pick this process's device."""
    world = _env_int("WORLD_SIZE", 1)
    rank = _env_int("RANK", 0)
    local = _env_int("LOCAL_RANK", rank)
    device = resolve_device(preference, local)
    if world <= 1:
        return DistContext(1, 0, 0, device, owns_group=False)
    if device.type == "cuda":
        torch.cuda.set_device(device)
    owns = False
    if not dist.is_initialized():
        backend = "nccl" if device.type == "cuda" else "gloo"
        kwargs = {"device_id": device} if device.type == "cuda" else {}
        dist.init_process_group(backend=backend, init_method="env://", world_size=world, rank=rank, **kwargs)
        owns = True
    return DistContext(dist.get_world_size(), dist.get_rank(), local, device, owns_group=owns)


def teardown(ctx: DistContext) -> None:
    """Destroy the process group if setup_distributed created it."""
    if ctx.owns_group and dist.is_initialized():
        dist.destroy_process_group()


def all_reduce_sum(values: torch.Tensor, ctx: DistContext) -> torch.Tensor:
    """Sum of ``values`` over all ranks (identity when not distributed)."""
    if ctx.distributed:
        values = values.clone()
        dist.all_reduce(values, op=dist.ReduceOp.SUM)
    return values


def barrier(ctx: DistContext) -> None:
    if ctx.distributed:
        dist.barrier()


def broadcast_object(obj, ctx: DistContext):
    """rank 0's ``obj`` on every rank (picklable python values only)."""
    if not ctx.distributed:
        return obj
    box = [obj]
    dist.broadcast_object_list(box, src=0)
    return box[0]
