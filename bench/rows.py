"""One benchmark result = one row (a flat JSON object); the schema every benchmark writes.

    {"id": "forward.cpu.b1_ms", "group": "forward", "name": "...", "value": 53.1, "unit": "ms",
     "repeats": 30, "notes": "...", "extra": {...}, "machine": {cpu, cores, torch_threads,
     load_1min, torch, numpy}, "peak_rss_mb": 512.0 | null, "peak_scope": "..." | null}

The harness (bench/__main__.py) adds "unit_name" (the subprocess that produced the row), and
"target" + "status" (bench/targets.py). ``id`` is stable (JSON consumers key on it); ``name`` is
for people.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from bench.machine import machine

GROUPS = ("cold_start", "folder", "forward", "train", "sizes", "encoding", "metrics")
STATUSES = ("pass", "miss", "none", "error")
ROW_KEYS = ("id", "group", "name", "value", "unit", "repeats", "notes", "extra", "machine", "peak_rss_mb", "peak_scope")
MACHINE_KEYS = ("cpu", "cores", "torch_threads", "load_1min", "torch")


@dataclass(frozen=True)
class Context:
    """What a benchmark function gets: quick (tiny repeat counts), threads (torch threads),
    scratch (a folder shared by the units of one harness run, deleted afterwards)."""

    quick: bool
    threads: int
    scratch: Path

    def torch(self):
        """torch, imported now, with set_num_threads(threads)."""
        import torch

        torch.set_num_threads(self.threads)
        return torch


def make_row(
    id: str,
    name: str,
    value: float | None,
    unit: str,
    threads: int | None,
    repeats: int | None = None,
    notes: str = "",
    extra: dict | None = None,
    peak_rss_mb: float | None = None,
    peak_scope: str | None = None,
    target: dict | None = None,
) -> dict:
    """A schema row stamped with the machine now (the load average is read per row).
    target: only for bounds that depend on the code measured (else bench/targets.py has it)."""
    group = id.split(".", 1)[0]
    if group not in GROUPS:
        raise ValueError(f"row id {id!r} must start with one of {GROUPS}")
    row = {
        "id": id,
        "group": group,
        "name": name,
        "value": None if value is None else float(value),
        "unit": unit,
        "repeats": repeats,
        "notes": notes,
        "extra": extra or {},
        "machine": machine(threads),
        "peak_rss_mb": None if peak_rss_mb is None else round(float(peak_rss_mb), 1),
        "peak_scope": peak_scope,
    }
    if target is not None:
        row["target"] = target
    return row


def validate_row(row: dict) -> None:
    """ValueError naming the first problem of a row (as the harness writes it, status included)."""
    if not isinstance(row, dict):
        raise ValueError(f"row must be a dict, got {type(row).__name__}")
    missing = [k for k in ROW_KEYS + ("status",) if k not in row]
    if missing:
        raise ValueError(f"row {row.get('id')!r} lacks keys {missing}")
    if row["group"] not in GROUPS or not str(row["id"]).startswith(row["group"] + "."):
        raise ValueError(f"row {row['id']!r}: group {row['group']!r} must be one of {GROUPS} and prefix the id")
    value = row["value"]
    if value is not None and (not isinstance(value, (int, float)) or math.isnan(value)):
        raise ValueError(f"row {row['id']!r}: value must be a number or null, got {value!r}")
    if row["status"] not in STATUSES:
        raise ValueError(f"row {row['id']!r}: status must be one of {STATUSES}, got {row['status']!r}")
    target = row.get("target")
    if target is not None and (target.get("op") not in ("<=", ">=") or not isinstance(target.get("value"), (int, float))):
        raise ValueError(f"row {row['id']!r}: target must be {{'op': '<=' | '>=', 'value': number}}, got {target!r}")
    lacking = [k for k in MACHINE_KEYS if k not in row["machine"]]
    if lacking:
        raise ValueError(f"row {row['id']!r}: machine lacks {lacking}")


def derived_rows(rows: list[dict]) -> list[dict]:
    """Ratios between rows of different subprocesses (side-by-side references): the cpu
    pipeline's forward against the PSGN baseline's, at batch 1 and batch 16."""
    by_id = {r["id"]: r for r in rows if r.get("value") is not None}
    out = []
    for num, den, id, name in (
        ("forward.cpu.b1_ms", "forward.psgn_cpu.b1_ms", "forward.cpu_over_psgn.b1", "cpu pipeline / PSGN latency, batch 1"),
        ("forward.psgn_cpu.b16_img_per_s", "forward.cpu.b16_img_per_s", "forward.psgn_over_cpu.b16", "PSGN / cpu pipeline throughput, batch 16 (= time ratio)"),
    ):
        if num in by_id and den in by_id and by_id[den]["value"] > 0:
            row = make_row(id, name, by_id[num]["value"] / by_id[den]["value"], "x", by_id[num]["machine"]["torch_threads"],
                           notes=f"{num} / {den} (separate processes, one after the other)")
            row["machine"] = dict(by_id[num]["machine"])
            out.append(row)
    return out
