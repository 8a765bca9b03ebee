"""docs/benchmarks.md from a harness result (the JSON of bench/results/latest.json).

    result = {"schema": 1, "command", "commit", "dirty", "started", "seconds", "quick", "threads",
              "machine", "rows": [row, ...], "errors": [{"unit", "message"}, ...]}

One table per group, in GROUPS order, with the target and pass / miss of each row; the intro
text is written here, so the whole file is regenerated on every run.
"""

from __future__ import annotations

from bench.rows import GROUPS

SCHEMA = 1

TITLES = {
    "cold_start": "Cold start: `pcfi` in a fresh process",
    "folder": "Folder throughput: `pcfi reconstruct FOLDER`, I/O included",
    "forward": "Model forward (no I/O, `torch.inference_mode`)",
    "train": "Training throughput per stage (cpu preset)",
    "sizes": "Model sizes",
    "encoding": "Grid encoding against bare nearest-neighbour queries",
    "metrics": "Metrics on 1024-point clouds",
}

ABOUT = {
    "cold_start": "Wall time from spawning the process to its exit; peak memory is the pcfi process's own peak RSS (os.wait4).",
    "folder": "The example photos and masks copied to img_000.jpg ... with masks/; wall time of the whole command, "
              "and images/s from the per-photo seconds of the sidecars (prepare + inference + write). "
              "Peak memory: the pcfi process's peak RSS.",
    "forward": "Random-init weights (seed 0, eval mode) unless the row says otherwise; real inputs (the example photos "
               "through the reconstruct preprocessing, so the partial cloud has one point per mask pixel). "
               "Batch-1 latency is the median over runs after warm-up, split by forward hooks; the PSGN baseline is "
               "the side-by-side reference. Peak memory: peak RSS of the benchmark's own process up to the end of the "
               "row (imports, model and inputs included).",
    "train": "The real training step (data loading, forward, losses, backward, Adam) of pc_from_image.training on a "
             "tiny procedural set rendered once for all stages (bench/train.py). Peak memory: peak RSS of the stage's "
             "own process.",
    "sizes": "Parameters per network and checkpoint sizes (fp32 weights; with Adam state in the notes). Peak memory: "
             "the whole unit's process.",
    "encoding": "Per method the worst of several input clouds (notes); methods interleaved per repeat so they share "
                "the load; ratios are medians of per-repeat ratios on the same input (bench/encoding.py). Peak "
                "memory: peak RSS of the whole encoding process (one for all rows).",
    "metrics": "Median ms per cloud pair; our exact EMD and POT's ot.emd2 on the same pairs, interleaved "
               "(bench/metrics.py). Peak memory: peak RSS of the whole metrics process (one for all rows).",
}

STATUS_TEXT = {"pass": "pass", "miss": "**miss**", "none": "", "error": "**error**"}


def fmt_value(value: float | None, unit: str) -> str:
    """A number for people: precision by magnitude, the unit after it ("53.1 ms", "1.27x")."""
    if value is None:
        return "-"
    a = abs(value)
    digits = 3 if a < 1 else 2 if a < 10 else 1 if a < 1000 else 0
    text = f"{value:,.{digits}f}"
    return f"{text}x" if unit == "x" else f"{text} {unit}"


def fmt_target(target: dict | None, unit: str) -> str:
    if target is None:
        return ""
    op = {"<=": "≤", ">=": "≥"}[target["op"]]
    return f"{op} {fmt_value(target['value'], unit)}"


def _cell(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def counts(rows: list[dict]) -> dict[str, int]:
    """Rows per status."""
    out = {s: 0 for s in ("pass", "miss", "none", "error")}
    for r in rows:
        out[r["status"]] += 1
    return out


def machine_line(m: dict) -> str:
    return (f"{m.get('cpu') or 'unknown CPU'}, {m.get('cores')} cores; torch {m.get('torch')} with {m.get('torch_threads')} "
            f"threads; 1-min load {m.get('load_1min')} at the start (each row's own load is in its table)")


def warnings(result: dict) -> list[str]:
    """Why these numbers may not be measurements: quick mode, a busy machine, failed units."""
    out = []
    if result.get("quick"):
        out.append("`--quick`: tiny repeat counts and sizes (a smoke test of the harness), not measurements.")
    cores = (result.get("machine") or {}).get("cores") or 0
    loads = [r["machine"].get("load_1min") for r in result["rows"] if r["machine"].get("load_1min") is not None]
    if cores and loads and max(loads) > 0.5 * cores + 0.5:
        out.append(f"busy machine: 1-min load up to {max(loads):.2f} on {cores} cores while measuring; timings are pessimistic.")
    if result.get("errors"):
        out.append(f"{len(result['errors'])} benchmark unit(s) failed (see the end of this file).")
    return out


def render_markdown(result: dict, json_name: str = "bench/results/latest.json") -> str:
    """The whole docs/benchmarks.md for a result (module docstring); json_name: where its JSON is."""
    rows = result["rows"]
    c = counts(rows)
    commit = result.get("commit") or "unknown"
    if result.get("dirty"):
        commit += " (with uncommitted changes)"
    lines = [
        "# Benchmarks",
        "",
        "<!-- Generated by `python -m bench` (bench/report.py); every run overwrites this file. -->",
        "",
        f"Generated by `{result['command']}` at commit `{commit}`, {result['started']} ({result['seconds']:.0f} s).",
        f"Targets (issue 7 unless the JSON says otherwise): {c['pass']} pass, {c['miss']} miss, {c['error']} error; "
        f"{c['none']} rows are references without a target. Every row, with its machine, load and details, is in "
        f"`{json_name}`.",
        "",
        f"Machine: {machine_line(result['machine'])}.",
        "",
    ]
    for w in warnings(result):
        lines.append(f"> **Note:** {w}")
    if warnings(result):
        lines.append("")
    lines += [
        "Each benchmark unit runs in a fresh subprocess (`python -m bench.worker`), so its peak memory is its own; "
        "peak memory is peak RSS in MiB (what each group measures is said under its title). Times are wall clock "
        "(`time.perf_counter`); `pcfi` runs get `OMP_NUM_THREADS` = the torch thread count. Re-run one group with "
        "`python -m bench --only GROUP`; the CUDA counterpart is `bench/gpu.sh`.",
        "",
    ]
    for group in GROUPS:
        grows = [r for r in rows if r["group"] == group]
        if not grows:
            continue
        lines += [f"## {TITLES[group]}", "", ABOUT[group], ""]
        lines += ["| benchmark | value | target | result | peak RSS | load | n | notes |", "|---|---:|---|---|---:|---:|---:|---|"]
        for r in grows:
            peak = f"{r['peak_rss_mb']:,.0f} MiB" if r.get("peak_rss_mb") is not None else ""
            load = r["machine"].get("load_1min")
            lines.append("| " + " | ".join(_cell(x) for x in (
                r["name"], fmt_value(r["value"], r["unit"]), fmt_target(r.get("target"), r["unit"]), STATUS_TEXT[r["status"]],
                peak, "" if load is None else f"{load:.2f}", r.get("repeats") or "", r.get("notes", ""))) + " |")
        lines.append("")
    if result.get("errors"):
        lines += ["## Failed units", ""]
        for e in result["errors"]:
            lines += [f"- `{e['unit']}`: {_cell(e['message'])}"]
        lines.append("")
    return "\n".join(lines)
