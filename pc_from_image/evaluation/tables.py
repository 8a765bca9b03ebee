"""The table layer: the only place where evaluation numbers are scaled for print.

Layout of the paper's Tables 1-3: one block per metric, rows = methods (one per checkpoint),
columns = categories, then "mean" (the mean of the category means: the paper's column and the
headline) and "mean (samples)" (the mean over all views). Scales: CD and EMD x1000
(metrics.report.TABLE_SCALE, as in Table 1), depth errors x10 (Table 3: "all numbers are scaled by
a factor of 10"); IoU and F-score as they are. Everything else (JSON per-view records and
per-category means) stays raw.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from pc_from_image.evaluation.evaluate import EvalResult

DEPTH_TABLE_SCALE = 10.0
"""Factor of the paper's Table 3 (depth estimation)."""
MEAN = "mean"
SAMPLE_MEAN = "mean (samples)"


@dataclass(frozen=True)
class TableMetric:
    """One block of the table."""

    key: str  # per-view record key (raw value)
    label: str  # block title as printed
    scale: float  # factor applied to every printed number of the block
    better: str  # "lower" or "higher"
    note: str  # one-line definition for the report header


def table_metrics(fscore_tau: float, iou_resolution: int) -> list[TableMetric]:
    """The blocks, in print order, for the evaluation's F-score threshold and IoU grid."""
    from pc_from_image.metrics.report import TABLE_SCALE

    return [
        TableMetric("chamfer_l2", "CD x1000", TABLE_SCALE, "lower", "Chamfer distance, paper eq. 4 (squared distances, both directions summed) x 1000"),
        TableMetric("emd", "EMD x1000", TABLE_SCALE, "lower", "exact Earth Mover's distance, paper eq. 5 (mean squared distance of the optimal bijection) x 1000"),
        TableMetric("iou", f"IoU ({iou_resolution}^3)", 1.0, "higher", f"GAL voxel IoU, paper eq. 6, {iou_resolution}^3 grid"),
        TableMetric("fscore", f"F-score@{fscore_tau:g}", 1.0, "higher", f"F-score at tau = {fscore_tau:g} protocol units (Tatarchenko et al. 2019)"),
        TableMetric("depth_mae", "Depth MAE x10", DEPTH_TABLE_SCALE, "lower", "mean |predicted - GT| camera z-depth over the GT mask, object units, x 10 (Table 3 scale)"),
        TableMetric("depth_rel_mae", "Rel. depth MAE x10", DEPTH_TABLE_SCALE, "lower", "as Depth MAE, depth relative to each one's object centre (centre placement factored out), x 10"),
    ]


@dataclass
class Block:
    """One metric's rows: values already scaled; None = not measured."""

    metric: TableMetric
    columns: list[str]  # categories + MEAN + SAMPLE_MEAN
    rows: list[tuple[str, list[float | None]]]  # (method name, one value per column)

    def best(self) -> list[float | None]:
        """Best value of each column over the methods (None when no method has one)."""
        out: list[float | None] = []
        pick = min if self.metric.better == "lower" else max
        for j in range(len(self.columns)):
            vals = [r[j] for _, r in self.rows if r[j] is not None]
            out.append(pick(vals) if vals else None)
        return out


def _scaled(value: float | None, scale: float) -> float | None:
    return None if value is None else value * scale


def build_blocks(result: EvalResult) -> list[Block]:
    """The table of an EvalResult: one Block per metric that some method measured."""
    cfg = result.header["config"]
    columns = [*result.categories, MEAN, SAMPLE_MEAN]
    blocks = []
    for metric in table_metrics(cfg["fscore_tau"], cfg["iou_resolution"]):
        rows = []
        for m in result.methods:
            s = m.summary
            values = [s["per_category"][metric.key].get(c) for c in result.categories]
            values += [s["category_mean"][metric.key], s["sample_mean"][metric.key]]
            rows.append((m.name, [_scaled(v, metric.scale) for v in values]))
        if any(v is not None for _, r in rows for v in r):
            blocks.append(Block(metric, columns, rows))
    return blocks


def header_lines(result: EvalResult) -> list[str]:
    """The report header as short "name: value" lines (markdown, rich and CSV comments share them)."""
    h = result.header
    d = h["data"]
    if d["kind"] == "synth":
        data = (
            f"synth {d['root']} (manifest seed {d['manifest_seed']}, {d['size']} px, status {d['status']}; "
            f"split {h['split']}: {d['objects']} objects x {d['views_per_object']} views = {d['views']} views)"
        )
    else:
        data = f"Pix3D {d['root']} ({d['category']}, split {h['split']}: {d['views']} images, first {d['train_count']} are train)"
    counts = ", ".join(f"{c} {n}" for c, n in h["samples_per_category"].items())
    commit = h["commit"]
    code = f"pcfi {h['package_version']}, commit {commit['hash'][:12]}{' (modified)' if commit['dirty'] else ''}" if commit else f"pcfi {h['package_version']}, commit unknown"
    cfg = h["config"]
    gt = f"{cfg['gt_points']}" if cfg["gt_points"] else "all stored"
    lines = [
        f"protocol: {h['protocol']} (unit: {h['unit']})",
        f"data: {data}",
        f"samples: {h['samples']} ({h['selection']}): {counts}",
        f"metrics: GT points {gt}; EMD on {cfg['emd_points']} vs {cfg['emd_points']} points (seeded resampling, seed {cfg['seed']}); "
        f"F-score tau {cfg['fscore_tau']:g}; IoU {cfg['iou_resolution']}^3",
        f"mean = mean of the category means (headline, as in the paper); {SAMPLE_MEAN} = mean over all views",
        f"code: {code}; torch {h['torch_version']} on {h['device']}",
    ]
    if h.get("depth_source") == "gt":
        lines.append("depth source: ground truth (oracle: the completion network on the GT partial cloud and GT centre)")
    elif h.get("depth_source") == "gt-center":
        lines.append("depth source: the predicted relative depth with the ground-truth centre (what the centre head's error costs)")
    elif h.get("depth_source") == "gt-depth":
        lines.append("depth source: the ground-truth relative depth with the predicted centre (what the relative depth's error costs)")
    pert = h.get("perturbation")
    if pert:
        noise = f"Gaussian noise at {pert['depth_noise_psnr']:g} dB PSNR on the predicted depth" if pert["depth_noise_psnr"] is not None else "no depth noise"
        lines.append(f"ablation: {noise}; focal length x {pert['focal_scale']:g} (evaluation/perturb.py)")
    return lines


def result_json(result: EvalResult) -> dict[str, Any]:
    """The whole report as plain JSON data: header, raw summaries and per-view records, scaled tables."""
    blocks = build_blocks(result)
    return {
        "header": result.header,
        "categories": result.categories,
        "table_metrics": [
            {"key": b.metric.key, "label": b.metric.label, "scale": b.metric.scale, "better": b.metric.better, "note": b.metric.note}
            for b in blocks
        ],
        "tables": {b.metric.label: {name: dict(zip(b.columns, values)) for name, values in b.rows} for b in blocks},
        "methods": [m.to_dict() for m in result.methods],
    }
