"""Model forward without I/O: latency at batch 1 and throughput at batch 16 under
torch.inference_mode, for the depth-intermediation network of each preset (random-init weights,
seed 0; eval mode) and the PSGN baseline at the cpu preset.

Inputs are real: the example photos (examples/*.jpg + masks) through the reconstruct
preprocessing (preprocess.prepare) at the preset's input size, cycled to the batch. The partial
cloud has one point per mask pixel, so the nearest-neighbour search of the encoding sees the
size it sees in use (zeros would not). The batch-1 latency is split by forward hooks into the
depth network, centre + back-projection + grid encoding (the gap between the depth net and the
completion module), the 3D CNN + key-point selection, and the folding decoder.
"""

from __future__ import annotations

import statistics
import time

from bench.machine import REPO
from bench.measure import self_peak_rss_mb
from bench.rows import make_row
from bench.timing import repeat_s
from pc_from_image.inference.weights import SHIPPED_WEIGHTS

SCOPE = "peak RSS of the bench process up to the end of this row (imports, model and inputs included)"
SHIPPED = REPO / SHIPPED_WEIGHTS  # what `pcfi reconstruct` uses by default


def example_batch(model_cfg, batch: int):
    """(image (B, 3, S, S) float32, mask (B, 1, S, S) float32, K (B, 4) float32, mask pixels per photo)."""
    import numpy as np
    import torch

    from bench.cli_runs import EXAMPLES, example_photos
    from pc_from_image.preprocess.prepare import Preprocessing, prepare

    pre = Preprocessing.from_checkpoint(model_cfg.preprocessing())
    items = [prepare(p, EXAMPLES / "masks" / f"{p.stem}.png", None, pre) for p in example_photos()]
    items = [items[i % len(items)] for i in range(batch)]
    image = torch.from_numpy(np.stack([p.image for p in items]))
    mask = torch.from_numpy(np.stack([p.mask for p in items]))[:, None].float()
    K = torch.tensor(np.stack([p.K.as_vector() for p in items]), dtype=torch.float32)
    return image, mask, K, [int(p.mask.sum()) for p in items]


class StageClock:
    """Forward hooks that stamp time.perf_counter() at the start and end of named sub-modules."""

    def __init__(self, modules: dict) -> None:
        self.t: dict[str, float] = {}
        for name, module in modules.items():
            module.register_forward_pre_hook(lambda m, a, n=name: self._mark(n + ".start"))
            module.register_forward_hook(lambda m, a, o, n=name: self._mark(n + ".end"))

    def _mark(self, key: str) -> None:
        self.t[key] = time.perf_counter()

    def parts_ms(self) -> dict[str, float]:
        t = self.t
        parts = {"depth": 1e3 * (t["depth.end"] - t["depth.start"]), "encoding": 1e3 * (t["completion.start"] - t["depth.end"])}
        if "folding.start" not in t:  # a head without folding (the cpu-surface presets: u = 1)
            return {**parts, "cnn": 1e3 * (t["completion.end"] - t["completion.start"])}
        return {**parts, "cnn": 1e3 * (t["folding.start"] - t["completion.start"]), "folding": 1e3 * (t["folding.end"] - t["folding.start"])}


def _counts(ctx, heavy: bool) -> dict:
    """Warm-ups, repeats and time budgets (s) per batch size; heavy = the paper preset."""
    if ctx.quick:
        return {"b1": (1, 2, None), "b16": None if heavy else (0, 1, None)}
    return {"b1": (3, 30, 30.0), "b16": (1, 5, 60.0)}


def _timed(ctx, prefix: str, label: str, fn_of_batch, heavy: bool, notes: str, clock: StageClock | None = None) -> list[dict]:
    """Rows for b1 latency (+ split when clock) and b16 throughput of fn_of_batch(batch)()."""
    counts = _counts(ctx, heavy)
    out = []
    warmup, repeats, budget = counts["b1"]
    fn = fn_of_batch(1)
    parts: list[dict] = []

    def call() -> None:
        fn()
        if clock is not None:
            parts.append(clock.parts_ms())

    times = repeat_s(call, warmup, repeats, budget, min_repeats=min(5, repeats))
    parts = parts[warmup:]
    ms = [1e3 * t for t in times]
    peak = self_peak_rss_mb()
    out.append(make_row(f"forward.{prefix}.b1_ms", f"{label}: latency, batch 1", statistics.median(ms), "ms", ctx.threads, repeats=len(ms),
                        notes=f"{notes}; min {min(ms):.1f} ms", peak_rss_mb=peak, peak_scope=SCOPE))
    if clock is not None and parts:
        for key, name in (("depth", "depth net"), ("encoding", "centre + back-projection + grid encoding"),
                          ("cnn", "3D CNN + key points"), ("folding", "folding decoder")):
            if key not in parts[0]:
                continue
            out.append(make_row(f"forward.{prefix}.b1.{key}_ms", f"{label}, batch 1: {name}", statistics.median(p[key] for p in parts), "ms",
                                ctx.threads, repeats=len(parts), notes="median over the batch-1 runs (forward hooks)",
                                peak_rss_mb=peak, peak_scope=SCOPE))
    if counts["b16"] is not None:
        warmup, repeats, budget = counts["b16"]
        times = repeat_s(fn_of_batch(16), warmup, repeats, budget, min_repeats=min(2, repeats))
        med = statistics.median(times)
        out.append(make_row(f"forward.{prefix}.b16_img_per_s", f"{label}: throughput, batch 16", 16 / med, "img/s", ctx.threads, repeats=len(times),
                            notes=f"{1e3 * med:.0f} ms per batch of 16", peak_rss_mb=self_peak_rss_mb(), peak_scope=SCOPE))
    return out


def pipeline_rows(ctx, preset: str, weights: str | None = None) -> list[dict]:
    """The depth-intermediation network of `preset` (random init), or of a checkpoint file."""
    torch = ctx.torch()
    from pc_from_image.config import get_preset
    from pc_from_image.models.pipeline import DepthIntermediationNet

    torch.manual_seed(0)
    if weights is None:
        model = DepthIntermediationNet(get_preset(preset)).eval()
        prefix, label, init = preset, f"{preset} preset", "random-init"
    else:
        from pc_from_image.training.checkpoint import load_model

        model, _ = load_model(weights, "cpu")
        prefix, label, init = "shipped", f"shipped weights ({SHIPPED.name})", "trained"
    model.for_inference()  # as pcfi reconstruct runs it (channels-last depth network on the CPU)
    cfg = model.config
    if cfg.completion_kind != "grid":
        raise ValueError(f"{label}: the stage split needs the grid completion (completion_kind 'grid')")
    stages = {"depth": model.depth_net, "completion": model.completion}
    if getattr(model.completion, "folding", None) is not None:
        stages["folding"] = model.completion.folding
    clock = StageClock(stages)
    notes_flip = "; depth.flip_test: the depth net runs on the crop and its mirror" if cfg.depth.flip_test else ""
    inputs = {b: example_batch(cfg, b) for b in (1, 16)}

    def fn_of_batch(b):
        image, mask, K, _ = inputs[b]

        def fn():
            with torch.inference_mode():
                return model(image, mask, K)

        return fn

    pixels = inputs[16][3]
    params = sum(p.numel() for p in model.parameters())
    notes = (f"{init}, for_inference(), S={cfg.depth.input_size}, k={cfg.completion.grid_k}, N={cfg.completion.num_points}, {params / 1e6:.2f} M params; "
             f"partial cloud {min(pixels)}-{max(pixels)} points (mask pixels of the examples){notes_flip}")
    return _timed(ctx, prefix, label, fn_of_batch, heavy=preset == "paper", notes=notes, clock=clock)


def psgn_rows(ctx, preset: str = "cpu") -> list[dict]:
    """The PSGN baseline (image -> points, no depth) at `preset`, random init: the side-by-side reference."""
    torch = ctx.torch()
    from pc_from_image.config import get_preset
    from pc_from_image.models.baselines.psgn import PSGN

    torch.manual_seed(0)
    cfg = get_preset(preset)
    model = PSGN(cfg).eval()
    inputs = {b: example_batch(cfg, b) for b in (1, 16)}

    def fn_of_batch(b):
        image, mask, _, _ = inputs[b]

        def fn():
            with torch.inference_mode():
                return model(image, mask)

        return fn

    params = sum(p.numel() for p in model.parameters())
    notes = f"random-init, S={cfg.depth.input_size}, psgn width {cfg.psgn.width}, N={cfg.psgn.num_points}, {params / 1e6:.2f} M params"
    return _timed(ctx, f"psgn_{preset}", f"PSGN baseline ({preset} preset)", fn_of_batch, heavy=preset == "paper", notes=notes)


def shipped_rows(ctx) -> list[dict]:
    """The shipped checkpoint (trained cpu preset): its partial clouds are real object surfaces."""
    if not SHIPPED.is_file():
        raise FileNotFoundError(f"{SHIPPED}: the shipped weights are missing")
    return pipeline_rows(ctx, "cpu", weights=str(SHIPPED))
