"""The evaluation report as files (markdown, CSV, JSON; written atomically) and on the terminal (rich).

All three files hold the same table (evaluation.tables.build_blocks): markdown rounds to 3
decimals, CSV and JSON keep every digit. JSON also holds the raw per-category means and every
per-view record.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

from pc_from_image.evaluation.evaluate import EvalResult
from pc_from_image.evaluation.tables import build_blocks, header_lines, result_json

MARKDOWN = "results.md"
CSV = "results.csv"
JSON = "results.json"


def _fmt(value: float | None) -> str:
    return "–" if value is None else f"{value:.3f}"


def to_markdown(result: EvalResult) -> str:
    """The report: a header list, then one table per metric; the best value of each column in bold."""
    h = result.header
    lines = [f"# pcfi evaluate: {h['data']['kind']} {h['split']} split, protocol {h['protocol']}", ""]
    lines += [f"- {line}" for line in header_lines(result)]
    lines += [f"- method `{m.name}`: {m.kind} checkpoint `{m.weights}`, stage {m.stage}, step {m.step}, sha256 {m.sha256[:16]}" for m in result.methods]
    for block in build_blocks(result):
        lines += ["", f"## {block.metric.label} ({block.metric.better} is better)", "", f"{block.metric.note}.", ""]
        lines.append("| method | " + " | ".join(block.columns) + " |")
        lines.append("|---|" + "---:|" * len(block.columns))
        best = block.best() if len(block.rows) > 1 else [None] * len(block.columns)
        for name, values in block.rows:
            cells = [f"**{_fmt(v)}**" if v is not None and v == b else _fmt(v) for v, b in zip(values, best)]
            lines.append(f"| {name.replace('|', chr(92) + '|')} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def to_csv(result: EvalResult) -> str:
    """One line per (metric, method): metric, scale, method, one column per category, mean, mean (samples).

    Values are the scaled table values with full precision (repr); empty = not measured.
    """
    blocks = build_blocks(result)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    columns = blocks[0].columns if blocks else [*result.categories]
    writer.writerow(["metric", "scale", "method", *columns])
    for block in blocks:
        for name, values in block.rows:
            writer.writerow([block.metric.label, repr(block.metric.scale), name, *("" if v is None else repr(v) for v in values)])
    return buf.getvalue()


def to_json_text(result: EvalResult, samples: bool = True) -> str:
    """result_json as text (strict JSON: no NaN); samples=False drops the per-view records."""
    data = result_json(result)
    if not samples:
        for m in data["methods"]:
            m.pop("samples")
    return json.dumps(data, indent=1, allow_nan=False) + "\n"


def write_outputs(result: EvalResult, out_dir: str | Path) -> dict[str, Path]:
    """results.md, results.csv, results.json in out_dir (created if needed), each written atomically."""
    from pc_from_image.io.atomic import atomic_write_text

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    texts = {MARKDOWN: to_markdown(result), CSV: to_csv(result), JSON: to_json_text(result)}
    return {name: atomic_write_text(out / name, text) for name, text in texts.items()}


def print_report(result: EvalResult, console: Any = None) -> None:
    """The header and one rich table per metric (best of each column in bold).

    Rows are methods as in the paper's Table 1; a table too wide for the terminal (13 categories)
    is printed turned, categories as rows, as the paper's Tables 2 and 3 are.
    """
    from rich.console import Console
    from rich.markup import escape
    from rich.measure import Measurement
    from rich.table import Table

    console = console or Console()
    h = result.header
    console.print(f"[bold]pcfi evaluate[/bold]: {h['data']['kind']} {h['split']} split, protocol {h['protocol']}")
    for line in header_lines(result):
        console.print(f"  {line}", markup=False, highlight=False)
    for block in build_blocks(result):
        title = f"{block.metric.label} ({block.metric.better} is better)"
        best = block.best() if len(block.rows) > 1 else [None] * len(block.columns)
        cells = [[f"[bold]{_fmt(v)}[/bold]" if v is not None and v == b else _fmt(v) for v, b in zip(values, best)] for _, values in block.rows]
        names = [escape(name) for name, _ in block.rows]
        table = Table(title=title, title_justify="left")
        table.add_column("method", no_wrap=True)
        for col in block.columns:
            table.add_column(col, justify="right", no_wrap=True)
        for name, row in zip(names, cells):
            table.add_row(name, *row)
        if Measurement.get(console, console.options.update(max_width=10_000), table).maximum > console.width:
            table = Table(title=title, title_justify="left")
            table.add_column("category", no_wrap=True)
            for name in names:
                table.add_column(name, justify="right")
            for j, col in enumerate(block.columns):
                table.add_row(col, *(row[j] for row in cells), end_section=j == len(result.categories) - 1)
        console.print(table)
