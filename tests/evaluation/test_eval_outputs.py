"""results.md / .csv / .json: written atomically, the same numbers in all three, scaling only in tables."""

import csv
import io
import json
import re

import pytest

from pc_from_image.evaluation.outputs import CSV, JSON, MARKDOWN, print_report, to_csv, to_json_text, to_markdown, write_outputs
from pc_from_image.evaluation.tables import DEPTH_TABLE_SCALE, MEAN, SAMPLE_MEAN, build_blocks
from pc_from_image.metrics.report import TABLE_SCALE


@pytest.fixture(scope="module")
def written(evaluated, tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "eval"
    paths = write_outputs(evaluated, out)
    return out, paths


def test_three_files_and_no_temporaries(written):
    out, paths = written
    assert sorted(p.name for p in out.iterdir()) == sorted([MARKDOWN, CSV, JSON])
    assert set(paths) == {MARKDOWN, CSV, JSON}


def test_scaling_lives_in_the_table_layer_only(evaluated, written):
    out, _ = written
    data = json.loads((out / JSON).read_text())
    scale = {t["key"]: t["scale"] for t in data["table_metrics"]}
    assert scale["chamfer_l2"] == TABLE_SCALE == 1000.0 and scale["emd"] == 1000.0
    assert scale["depth_mae"] == DEPTH_TABLE_SCALE == 10.0 and scale["iou"] == 1.0 and scale["fscore"] == 1.0
    labels = {t["key"]: t["label"] for t in data["table_metrics"]}
    for m_json, m in zip(data["methods"], evaluated.methods):
        # Per-view records and summaries are raw: the JSON holds exactly the library's numbers.
        assert m_json["samples"] == m.samples
        assert m_json["per_category"] == m.summary["per_category"]
        for key in m.measured:
            if key not in labels:
                continue
            table = data["tables"][labels[key]][m.name]
            for cat in evaluated.categories:
                assert table[cat] == m.summary["per_category"][key][cat] * scale[key]
            assert table[MEAN] == m.summary["category_mean"][key] * scale[key]
            assert table[SAMPLE_MEAN] == m.summary["sample_mean"][key] * scale[key]
    joint = next(m for m in data["methods"] if m["stage"] == "joint")
    assert joint["samples"][0]["chamfer_l2"] == evaluated.methods[0].samples[0]["chamfer_l2"]  # raw, not x1000


def test_csv_json_and_markdown_agree(written):
    out, _ = written
    data = json.loads((out / JSON).read_text())
    rows = list(csv.reader(io.StringIO((out / CSV).read_text())))
    header, body = rows[0], rows[1:]
    assert header == ["metric", "scale", "method", "chair", "table", MEAN, SAMPLE_MEAN]
    assert len(body) == len(data["table_metrics"]) * len(data["methods"]) == 6 * 4
    md = (out / MARKDOWN).read_text()
    for metric, scale, method, *cells in body:
        table = data["tables"][metric][method]
        for col, cell in zip(header[3:], cells):
            want = table[col]
            assert (cell == "") == (want is None), (metric, method, col)
            if want is not None:
                assert float(cell) == want  # full precision in CSV
        md_line = next(line for line in md.splitlines()[md.splitlines().index(f"## {metric} ({_better(data, metric)} is better)") :] if line.startswith(f"| {method} |"))
        md_cells = [c.strip().strip("*") for c in md_line.strip("|").split("|")[1:]]
        assert md_cells == ["–" if table[c] is None else f"{table[c]:.3f}" for c in header[3:]]


def _better(data, label):
    return next(t["better"] for t in data["table_metrics"] if t["label"] == label)


def test_markdown_bolds_the_best_method_and_names_the_setup(evaluated, written):
    out, _ = written
    md = (out / MARKDOWN).read_text()
    for needle in ["protocol: object", "split test", "manifest seed 0", "samples: 6", "chair 3, table 3", f"pcfi {evaluated.header['package_version']}",
                   "mean of the category means", "EMD on 256 vs 256 points"]:
        assert needle in md, needle
    for block in build_blocks(evaluated):
        best = block.best()
        section = md.split(f"## {block.metric.label} (")[1].split("\n## ")[0]
        bold = re.findall(r"\*\*([0-9.]+)\*\*", section)
        expected = [f"{v:.3f}" for _, vals in block.rows for j, v in enumerate(vals) if v is not None and v == best[j]]
        assert sorted(bold) == sorted(expected) and bold
        for j, col in enumerate(block.columns):
            if best[j] is not None:
                winner = next(name for name, vals in block.rows if vals[j] == best[j])
                row = next(line for line in section.splitlines() if line.startswith(f"| {winner} |"))
                assert f"**{best[j]:.3f}**" in row


def test_text_renderers_are_deterministic(evaluated):
    assert to_markdown(evaluated) == to_markdown(evaluated) and to_csv(evaluated) == to_csv(evaluated)
    summary = json.loads(to_json_text(evaluated, samples=False))
    assert all("samples" not in m for m in summary["methods"]) and summary["header"]["samples"] == 6


def test_rich_report_prints_every_block(evaluated):
    from rich.console import Console

    console = Console(record=True, width=200)
    print_report(evaluated, console)
    text = console.export_text()
    for block in build_blocks(evaluated):
        assert block.metric.label in text
    assert "joint (joint/best.pt)" in text and "mean (samples)" in text


def test_rich_report_turns_tables_too_wide_for_the_terminal(evaluated):
    from rich.console import Console

    wide, narrow = Console(record=True, width=200), Console(record=True, width=50)
    print_report(evaluated, wide)
    print_report(evaluated, narrow)
    wide_text = wide.export_text()
    assert "┃ category " not in wide_text and "┃ method " in wide_text  # rows = methods, as Table 1
    text = narrow.export_text()
    assert "┃ category " in text and "│ mean (samples) │" in text  # rows = categories, as Tables 2 and 3
    assert max(len(line) for line in text.splitlines()) <= 50
