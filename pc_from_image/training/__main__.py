"""`python -m pc_from_image.training [pcfi train options]`: the torchrun entry point.

    torchrun --nproc_per_node=4 -m pc_from_image.training --stage joint --data DATA --out runs/joint

Each process runs `pcfi train` with the same options; training.loop reads RANK / WORLD_SIZE /
LOCAL_RANK from the environment torchrun sets and joins the job (gloo on CPU, NCCL on CUDA).
"""

from __future__ import annotations

import typer

from pc_from_image.cli.train import train

app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)
app.command()(train)

if __name__ == "__main__":
    app()
