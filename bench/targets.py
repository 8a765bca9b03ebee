"""Targets per row id (issue 7 unless noted) and the pass / miss rule."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Target:
    """op "<=" (value must not exceed bound) or ">=" (value must reach bound); source: who set it."""

    op: str
    value: float
    source: str

    def as_dict(self) -> dict:
        return {"op": self.op, "value": self.value, "source": self.source}


TARGETS: dict[str, Target] = {
    "cold_start.help_s": Target("<=", 0.5, "issue 7"),
    "cold_start.one_image_s": Target("<=", 3.0, "issue 7"),
    "cold_start.one_image_over_torch": Target("<=", 1.5, "issue 16"),
    "folder.img_per_s": Target(">=", 15.0, "issue 7"),
    "forward.cpu.b1_ms": Target("<=", 60.0, "issue 7"),
    "forward.cpu.b16_img_per_s": Target(">=", 25.0, "issue 7"),
    "train.joint.samples_per_s": Target(">=", 8.0, "bench/train.py (training issue)"),
    "encoding.ours_ms": Target("<=", 25.0, "issue 2"),
    "encoding.ours_over_ckdtree": Target("<=", 1.3, "issue 7"),
    "metrics.chamfer_l2_ms": Target("<=", 5.0, "issue 2"),
    "metrics.emd_exact_ms": Target("<=", 100.0, "issue 7"),
}


def target_for(row: dict) -> dict | None:
    """The row's target as {"op", "value", "source"}: TARGETS first, else the row's own (bounds
    that come from the measured code, such as the approximate EMD's stated error bound)."""
    if row["id"] in TARGETS:
        return TARGETS[row["id"]].as_dict()
    return row.get("target")


def judge(value: float | None, target: dict | None) -> str:
    """"error" (no value), "none" (no target), else "pass" or "miss"."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "error"
    if target is None:
        return "none"
    if target["op"] == "<=":
        return "pass" if value <= target["value"] else "miss"
    if target["op"] == ">=":
        return "pass" if value >= target["value"] else "miss"
    raise ValueError(f"target op must be '<=' or '>=', got {target['op']!r}")


def apply_targets(row: dict) -> dict:
    """The row with "target" and "status" set (a new dict)."""
    out = dict(row)
    out["target"] = target_for(row)
    out["status"] = judge(row.get("value"), out["target"])
    return out
