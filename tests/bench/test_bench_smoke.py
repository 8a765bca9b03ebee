"""The benchmark harness (bench/): report generation on a made-up result set (tables, pass / miss
against targets, the JSON schema), unit selection, the process measurement, and one real row
(`pcfi --help`) through `python -m bench`. Nothing here asserts a speed."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from bench.__main__ import build_result, finish_rows  # noqa: E402
from bench.report import TITLES, fmt_target, fmt_value, render_markdown  # noqa: E402
from bench.rows import GROUPS, MACHINE_KEYS, derived_rows, make_row, validate_row  # noqa: E402
from bench.targets import TARGETS, judge  # noqa: E402
from bench.timing import repeat_s  # noqa: E402
from bench.units import BY_NAME, UNITS, select  # noqa: E402


def fake_rows() -> list[dict]:
    """A made-up result set: one passing and one missing row per target direction, a reference,
    a failed measurement, a row with its own target and a name with a pipe in it."""
    return [
        make_row("cold_start.help_s", "pcfi --help", 0.2, "s", 2, repeats=5, peak_rss_mb=30.0, peak_scope="pcfi"),
        make_row("forward.cpu.b1_ms", "cpu preset: latency, batch 1", 75.0, "ms", 2, repeats=30, notes="a | b"),
        make_row("forward.psgn_cpu.b1_ms", "PSGN: latency, batch 1", 25.0, "ms", 2, repeats=30),
        make_row("forward.cpu.b16_img_per_s", "cpu preset: throughput, batch 16", 25.0, "img/s", 2),
        make_row("folder.img_per_s", "folder | whole command", 14.9, "img/s", 2),
        make_row("encoding.pcu_ms", "point_cloud_utils", 9.5, "ms", 2),
        make_row("metrics.emd_exact_ms", "exact EMD", None, "ms", 2),
        make_row("metrics.emd_approx_max_excess", "approx EMD excess", 3.0, "%", 2, target={"op": "<=", "value": 2.0, "source": "code"}),
    ]


def test_judge_applies_both_directions_boundaries_and_missing_values():
    le, ge = {"op": "<=", "value": 60.0}, {"op": ">=", "value": 15.0}
    assert [judge(v, le) for v in (59.9, 60.0, 60.1)] == ["pass", "pass", "miss"]
    assert [judge(v, ge) for v in (14.9, 15.0, 16.0)] == ["miss", "pass", "pass"]
    assert judge(None, le) == "error" and judge(float("nan"), le) == "error"
    assert judge(3.0, None) == "none"
    with pytest.raises(ValueError, match="op"):
        judge(1.0, {"op": "<", "value": 2.0})


def test_issue_7_targets_are_the_stated_ones():
    want = {"cold_start.help_s": ("<=", 0.5), "cold_start.one_image_s": ("<=", 3.0), "folder.img_per_s": (">=", 15.0),
            "forward.cpu.b1_ms": ("<=", 60.0), "forward.cpu.b16_img_per_s": (">=", 25.0),
            "encoding.ours_over_ckdtree": ("<=", 1.3), "metrics.emd_exact_ms": ("<=", 100.0)}
    for id, (op, value) in want.items():
        assert (TARGETS[id].op, TARGETS[id].value, TARGETS[id].source) == (op, value, "issue 7"), id


def test_finished_rows_carry_statuses_targets_machine_and_validate():
    rows = finish_rows(fake_rows())
    status = {r["id"]: r["status"] for r in rows}
    assert status["cold_start.help_s"] == "pass"
    assert status["forward.cpu.b1_ms"] == "miss"
    assert status["forward.cpu.b16_img_per_s"] == "pass"  # >= 25 reached exactly
    assert status["folder.img_per_s"] == "miss"
    assert status["encoding.pcu_ms"] == "none"
    assert status["metrics.emd_exact_ms"] == "error"
    assert status["metrics.emd_approx_max_excess"] == "miss"  # the row's own bound is used
    ratio = next(r for r in rows if r["id"] == "forward.cpu_over_psgn.b1")
    assert ratio["value"] == pytest.approx(75.0 / 25.0) and ratio["unit"] == "x" and ratio["status"] == "none"
    for r in rows:
        assert set(MACHINE_KEYS) <= set(r["machine"]) and r["machine"]["torch_threads"] == 2


def test_derived_rows_need_both_sides():
    only_cpu = [make_row("forward.cpu.b1_ms", "x", 50.0, "ms", 2)]
    assert derived_rows(only_cpu) == []


def test_validate_row_names_the_problem():
    good = finish_rows([make_row("sizes.cpu.pipeline.params_m", "params", 7.2, "M", 2)])[0]
    validate_row(good)
    with pytest.raises(ValueError, match="lacks keys"):
        validate_row({k: v for k, v in good.items() if k != "status"})
    with pytest.raises(ValueError, match="status"):
        validate_row(dict(good, status="ok"))
    with pytest.raises(ValueError, match="group"):
        validate_row(dict(good, group="forward"))
    with pytest.raises(ValueError, match="value"):
        validate_row(dict(good, value="7.2"))
    with pytest.raises(ValueError, match="target"):
        validate_row(dict(good, target={"op": "<", "value": 1}))
    with pytest.raises(ValueError, match="must start with"):
        make_row("speed.x", "x", 1.0, "s", 2)


def test_result_json_schema_round_trips(tmp_path):
    result = build_result(fake_rows(), [{"unit": "metrics", "message": "exit code 1"}], "python -m bench --quick", "2025-01-01 00:00 UTC", 12.3, True, 2)
    for key in ("schema", "command", "commit", "dirty", "started", "seconds", "quick", "threads", "machine", "rows", "errors"):
        assert key in result, key
    back = json.loads(json.dumps(result))
    assert back == result
    for r in back["rows"]:
        validate_row(r)


def _tables(md: str) -> dict[str, list[list[str]]]:
    """{section title: table rows split into cells (pipes escaped as \\| stay inside a cell)}."""
    out, title = {}, None
    for line in md.splitlines():
        if line.startswith("## "):
            title = line[3:]
            out[title] = []
        elif line.startswith("|") and title is not None:
            cells = [c.strip().replace("\\|", "|") for c in line.replace("\\|", "\x00").strip("|").split("|")]
            out[title].append([c.replace("\x00", "|") for c in cells])
    return out


def test_markdown_has_header_machine_one_table_per_group_and_pass_miss():
    result = build_result(fake_rows(), [{"unit": "metrics", "message": "exit code 1"}], "python -m bench --quick", "2025-01-01 00:00 UTC", 12.3, True, 2)
    md = render_markdown(result)
    assert md.startswith("# Benchmarks")
    assert "`python -m bench --quick`" in md and f"`{result['commit'] or 'unknown'}" in md
    assert "Machine: " in md and "2 threads" in md
    assert "--quick" in md.split("## ")[0]  # the not-a-measurement warning is in the header
    tables = _tables(md)
    groups_present = [g for g in GROUPS if any(r["group"] == g for r in result["rows"])]
    assert [t for t in tables if t != "Failed units"] == [TITLES[g] for g in groups_present]
    assert groups_present == ["cold_start", "folder", "forward", "encoding", "metrics"]  # GROUPS order, empty groups left out
    assert "Failed units" in md and "exit code 1" in md
    header = ["benchmark", "value", "target", "result", "peak RSS", "load", "n", "notes"]
    by_name = {}
    for title, table in tables.items():
        if title == "Failed units":
            continue
        assert table[0] == header
        for cells in table[2:]:
            assert len(cells) == len(header), cells
            by_name[cells[0]] = cells
    assert by_name["cpu preset: latency, batch 1"][1:4] == ["75.0 ms", "≤ 60.0 ms", "**miss**"]
    assert by_name["cpu preset: latency, batch 1"][7] == "a | b"
    assert by_name["pcfi --help"][1:5] == ["0.200 s", "≤ 0.500 s", "pass", "30 MiB"]
    assert by_name["folder | whole command"][2:4] == ["≥ 15.0 img/s", "**miss**"]
    assert by_name["point_cloud_utils"][2:4] == ["", ""]
    assert by_name["exact EMD"][1:4] == ["-", "≤ 100.0 ms", "**error**"]
    assert by_name["cpu pipeline / PSGN latency, batch 1"][1] == "3.00x"


def test_value_formatting():
    assert fmt_value(0.1234, "s") == "0.123 s"
    assert fmt_value(53.14, "ms") == "53.1 ms"
    assert fmt_value(1244.4, "ms") == "1,244 ms"
    assert fmt_value(1.27, "x") == "1.27x"
    assert fmt_value(None, "ms") == "-"
    assert fmt_target({"op": ">=", "value": 25.0}, "img/s") == "≥ 25.0 img/s"


def test_select_expands_groups_adds_needs_and_rejects_unknown_names():
    assert [u.name for u in select("train:joint", quick=True)] == ["train:data", "train:joint"]
    forward_quick = [u.name for u in select("forward", quick=True)]
    assert forward_quick == ["forward:cpu", "forward:paper", "forward:psgn"]
    assert "forward:shipped" in [u.name for u in select("forward", quick=False)]
    assert [u.name for u in select("forward:shipped", quick=True)] == ["forward:shipped"]  # named exactly
    assert {u.group for u in select(None, quick=False)} == set(GROUPS)
    assert len(select(None, quick=False)) == len(UNITS)
    with pytest.raises(ValueError, match="unknown benchmark 'speed'"):
        select("forward,speed", quick=True)
    for u in UNITS:
        assert u.group in GROUPS and all(n in BY_NAME for n in u.needs)


_MEASURE_SCRIPT = """
import sys
from bench.measure import run_measured
m = run_measured([sys.executable, "-c", "b = b'x' * (80 * 2**20); print('done')"], timeout_s=60)
assert m.returncode == 0 and not m.timed_out and "done" in m.output, m
assert m.peak_rss_mb >= 75, m  # the 80 MiB it wrote
small = run_measured([sys.executable, "-c", "pass"], timeout_s=60)
assert small.peak_rss_mb < m.peak_rss_mb - 50, (small, m)  # per child, not the largest child so far
failed = run_measured([sys.executable, "-c", "import sys; sys.exit(3)"])
assert failed.returncode == 3, failed
slow = run_measured([sys.executable, "-c", "import time; time.sleep(60)"], timeout_s=0.5)
assert slow.timed_out and slow.returncode < 0, slow
print("ok")
"""


def test_run_measured_reports_the_childs_own_peak_and_kills_on_timeout():
    # Run from a small fresh parent, as `python -m bench` does: Linux counts the forked copy of the
    # parent (before exec) in the child's ru_maxrss, so inside a large pytest process every child
    # would report at least pytest's own size (see bench/measure.py).
    proc = subprocess.run([sys.executable, "-c", _MEASURE_SCRIPT], cwd=REPO, env=dict(os.environ, PYTHONPATH=str(REPO)),
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr


def test_repeat_s_counts_calls_and_stops_at_the_budget():
    calls = []
    times = repeat_s(lambda: calls.append(1), warmup=2, repeats=4)
    assert len(times) == 4 and len(calls) == 6
    import time

    calls.clear()
    times = repeat_s(lambda: (calls.append(1), time.sleep(0.01)), warmup=0, repeats=1000, budget_s=0.02, min_repeats=1)
    assert len(times) == 2 == len(calls)  # each call sleeps >= 10 ms: the budget is spent after two
    with pytest.raises(ValueError):
        repeat_s(lambda: None, warmup=0, repeats=0)


def test_harness_runs_one_real_row_end_to_end(tmp_path):
    md, js = tmp_path / "b.md", tmp_path / "b.json"
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.run([sys.executable, "-m", "bench", "--quick", "--only", "cold_start:help", "--out-md", str(md), "--out-json", str(js)],
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(js.read_text())
    assert result["quick"] is True and result["errors"] == [] and result["threads"] == 2
    (row,) = result["rows"]
    validate_row(row)
    assert row["id"] == "cold_start.help_s" and row["unit_name"] == "cold_start:help"
    assert row["value"] > 0 and row["repeats"] == 2 and row["status"] in ("pass", "miss")
    assert row["peak_rss_mb"] > 0 and "pcfi" in row["peak_scope"]
    assert row["target"] == {"op": "<=", "value": 0.5, "source": "issue 7"}
    text = md.read_text()
    assert "| pcfi --help |" in text and "--only cold_start:help" in text


def test_gpu_script_says_clearly_when_there_is_no_cuda():
    import torch

    if torch.cuda.is_available():
        pytest.skip("a CUDA device is present: the message path is not reachable")
    proc = subprocess.run(["bash", str(REPO / "bench" / "gpu.sh")], cwd=REPO, capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, PYTHON=sys.executable))
    assert proc.returncode == 2
    assert proc.stderr.startswith("bench/gpu.sh: ") and ("without CUDA" in proc.stderr or "no CUDA device" in proc.stderr)
    assert proc.stdout == ""


def test_render_only_rewrites_the_markdown_from_the_json(tmp_path):
    from bench.__main__ import main
    from bench.machine import write_json

    result = build_result(fake_rows(), [], "python -m bench", "2025-01-01 00:00 UTC", 1.0, False, 2)
    js, md = write_json(tmp_path / "r.json", result), tmp_path / "out" / "b.md"
    assert main(["--render-only", "--out-json", str(js), "--out-md", str(md)]) == 0
    assert md.read_text() == render_markdown(result, str(js.resolve())) + "\n"
    with pytest.raises(SystemExit):
        main(["--render-only", "--out-json", str(tmp_path / "missing.json"), "--out-md", str(md)])
