"""The benchmark units: each runs in a fresh subprocess (bench/worker.py) so that its peak memory
is its own. `--only` takes unit names or group names (a group selects all of its units)."""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Unit:
    """name: what --only takes; group: the docs table; func: "module:function" taking (ctx, **kwargs)
    and returning rows; quick: also runs under --quick; needs: units that must run first."""

    name: str
    group: str
    func: str
    kwargs: dict = field(default_factory=dict)
    quick: bool = True
    needs: tuple[str, ...] = ()

    def call(self, ctx) -> list[dict]:
        module, _, attr = self.func.partition(":")
        return getattr(importlib.import_module(module), attr)(ctx, **self.kwargs)


UNITS: tuple[Unit, ...] = (
    Unit("cold_start:help", "cold_start", "bench.cli_runs:help_rows"),
    Unit("cold_start:reconstruct", "cold_start", "bench.cli_runs:one_image_rows"),
    Unit("folder", "folder", "bench.cli_runs:folder_rows"),
    Unit("forward:cpu", "forward", "bench.forward:pipeline_rows", {"preset": "cpu"}),
    Unit("forward:paper", "forward", "bench.forward:pipeline_rows", {"preset": "paper"}),
    Unit("forward:psgn", "forward", "bench.forward:psgn_rows", {"preset": "cpu"}),
    Unit("forward:shipped", "forward", "bench.forward:shipped_rows", quick=False),
    Unit("train:data", "train", "bench.train:data_rows"),
    Unit("train:depth", "train", "bench.train:stage_rows", {"stage": "depth"}, needs=("train:data",)),
    Unit("train:completion", "train", "bench.train:stage_rows", {"stage": "completion"}, needs=("train:data",)),
    Unit("train:completion_cached", "train", "bench.train:stage_rows", {"stage": "completion", "cached": True}, needs=("train:data",)),
    Unit("train:joint", "train", "bench.train:stage_rows", {"stage": "joint"}, needs=("train:data",)),
    Unit("train:psgn", "train", "bench.train:stage_rows", {"stage": "psgn"}, quick=False, needs=("train:data",)),
    Unit("train:pcn", "train", "bench.train:stage_rows", {"stage": "pcn"}, quick=False, needs=("train:data",)),
    Unit("sizes", "sizes", "bench.train:size_rows"),
    Unit("encoding", "encoding", "bench.encoding:rows"),
    Unit("metrics", "metrics", "bench.metrics:rows"),
)
BY_NAME = {u.name: u for u in UNITS}


def select(only: str | None, quick: bool) -> list[Unit]:
    """Units to run, in UNITS order: all (only None) or those named / in the named groups, plus
    what they need. Under quick, units with quick=False are left out unless named exactly.
    ValueError for an unknown name."""
    if only is None:
        chosen = {u.name for u in UNITS if u.quick or not quick}
    else:
        names = [n.strip() for n in only.split(",") if n.strip()]
        if not names:
            raise ValueError("--only: give unit or group names, comma-separated")
        groups = {u.group for u in UNITS}
        chosen = set()
        for n in names:
            if n in BY_NAME:
                chosen.add(n)
            elif n in groups:
                chosen |= {u.name for u in UNITS if u.group == n and (u.quick or not quick)}
            else:
                raise ValueError(f"--only: unknown benchmark {n!r}; groups: {', '.join(sorted(groups))}; units: {', '.join(BY_NAME)}")
    for name in list(chosen):
        chosen |= set(BY_NAME[name].needs)
    return [u for u in UNITS if u.name in chosen]
