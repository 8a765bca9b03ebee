"""`python -m bench`: run every benchmark, write docs/benchmarks.md and bench/results/latest.json.

    python -m bench                          # everything (minutes on 2 cores)
    python -m bench --quick                  # tiny repeat counts: a smoke test of the harness
    python -m bench --only forward,metrics   # groups or units (see --list)
    python -m bench --threads 2 --out-md docs/benchmarks.md --out-json bench/results/latest.json
    python -m bench --render-only            # rewrite the markdown from the JSON (after editing report.py)

Each unit (bench/units.py) runs in a fresh `python -m bench.worker` process; its peak RSS comes
from os.wait4 and is given to its rows unless a row measured its own (a pcfi process, a phase of
the forward benchmark). Targets and pass / miss: bench/targets.py; the markdown: bench/report.py.
Exit code 0 when every unit ran (missed targets included), 1 when a unit failed.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import shlex
import sys
import tempfile
import time
from pathlib import Path

from bench.machine import REPO, git_commit, machine, write_json
from bench.measure import run_measured
from bench.report import SCHEMA, render_markdown
from bench.rows import derived_rows, validate_row
from bench.targets import apply_targets
from bench.units import UNITS, Unit, select

DEFAULT_MD = REPO / "docs" / "benchmarks.md"
DEFAULT_JSON = REPO / "bench" / "results" / "latest.json"


def run_unit(unit: Unit, quick: bool, threads: int, scratch: Path, timeout_s: float) -> tuple[list[dict], str | None, float]:
    """(rows with peak memory filled in, error message or None, wall seconds) of one unit."""
    out = scratch / f"{unit.name.replace(':', '-')}.json"
    cmd = [sys.executable, "-m", "bench.worker", unit.name, "--json", str(out), "--threads", str(threads), "--scratch", str(scratch)]
    if quick:
        cmd.append("--quick")
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), MKL_NUM_THREADS=str(threads))
    env["PYTHONPATH"] = os.pathsep.join([str(REPO)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    m = run_measured(cmd, cwd=REPO, env=env, timeout_s=timeout_s)
    if m.returncode != 0 or not out.is_file():
        why = f"timed out after {timeout_s:.0f} s" if m.timed_out else f"exit code {m.returncode}"
        tail = " ".join(m.output.strip().splitlines()[-3:]) if m.output.strip() else ""
        return [], f"{why}; {tail}".strip("; "), m.wall_s
    rows = json.loads(out.read_text())["rows"]
    for row in rows:
        row["unit_name"] = unit.name
        if row.get("peak_rss_mb") is None:
            row["peak_rss_mb"] = round(m.peak_rss_mb, 1)
            row["peak_scope"] = f"peak RSS of the whole `{unit.name}` process (os.wait4)"
    return rows, None, m.wall_s


def finish_rows(rows: list[dict]) -> list[dict]:
    """Derived ratios appended, targets and statuses applied, every row validated."""
    rows = rows + [dict(r, unit_name="derived", peak_rss_mb=None, peak_scope=None) for r in derived_rows(rows)]
    rows = [apply_targets(r) for r in rows]
    for r in rows:
        validate_row(r)
    return rows


def build_result(rows: list[dict], errors: list[dict], command: str, started: str, seconds: float, quick: bool, threads: int) -> dict:
    return {"schema": SCHEMA, "command": command, **git_commit(), "started": started, "seconds": round(seconds, 1), "quick": quick,
            "threads": threads, "machine": machine(threads), "rows": finish_rows(rows), "errors": errors}


def write_markdown(path: Path, result: dict, json_path: Path) -> None:
    """render_markdown(result) written atomically to path, naming json_path (repo-relative when inside)."""
    from pc_from_image.io.atomic import atomic_write_text

    json_path = Path(json_path).resolve()
    name = str(json_path.relative_to(REPO)) if json_path.is_relative_to(REPO) else str(json_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, render_markdown(result, name) + "\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench", description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="tiny repeat counts and sizes (CI smoke, < 60 s on an idle 2-core machine)")
    ap.add_argument("--only", default=None, metavar="NAME[,NAME]", help="groups or units to run (see --list)")
    ap.add_argument("--threads", type=int, default=2, help="torch threads in every benchmark (default 2 = the target machine's cores)")
    ap.add_argument("--out-md", type=Path, default=DEFAULT_MD, help=f"markdown report (default {DEFAULT_MD.relative_to(REPO)})")
    ap.add_argument("--out-json", type=Path, default=DEFAULT_JSON, help=f"JSON with every row (default {DEFAULT_JSON.relative_to(REPO)})")
    ap.add_argument("--unit-timeout", type=float, default=None, help="seconds before a unit is killed (default 180 quick, 1800 full)")
    ap.add_argument("--list", action="store_true", help="print the groups and units, then exit")
    ap.add_argument("--render-only", action="store_true", help="run nothing: rewrite --out-md from the existing --out-json")
    args = ap.parse_args(argv)
    if args.list:
        for u in UNITS:
            print(f"{u.group:11s} {u.name:24s} {'' if u.quick else '(not in --quick)'}")
        return 0
    if args.render_only:
        if not args.out_json.is_file():
            ap.error(f"--render-only: {args.out_json} does not exist; run the benchmarks first")
        write_markdown(args.out_md, json.loads(args.out_json.read_text()), args.out_json)
        print(f"{args.out_md} rewritten from {args.out_json}", file=sys.stderr)
        return 0
    if args.threads < 1:
        ap.error(f"--threads must be >= 1, got {args.threads}")
    try:
        units = select(args.only, args.quick)
    except ValueError as exc:
        ap.error(str(exc))
    timeout = args.unit_timeout or (180.0 if args.quick else 1800.0)
    command = "python -m bench" + "".join(f" {shlex.quote(a)}" for a in (sys.argv[1:] if argv is None else argv))
    started = dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    t0 = time.perf_counter()
    rows, errors = [], []
    with tempfile.TemporaryDirectory(prefix="pcfi-bench-") as scratch:
        for i, unit in enumerate(units, 1):
            failed_needs = [n for n in unit.needs if any(e["unit"] == n for e in errors)]
            if failed_needs:
                errors.append({"unit": unit.name, "message": f"skipped: {', '.join(failed_needs)} failed"})
                continue
            print(f"[{i}/{len(units)}] {unit.name} ...", end="", file=sys.stderr, flush=True)
            got, error, wall = run_unit(unit, args.quick, args.threads, Path(scratch), timeout)
            print(f" {wall:.1f} s, {len(got)} rows" + (f", FAILED: {error}" if error else ""), file=sys.stderr, flush=True)
            rows += got
            if error:
                errors.append({"unit": unit.name, "message": error})
    result = build_result(rows, errors, command, started, time.perf_counter() - t0, args.quick, args.threads)
    write_json(args.out_json, result)
    write_markdown(args.out_md, result, args.out_json)
    n_miss = sum(r["status"] == "miss" for r in result["rows"])
    print(f"{len(result['rows'])} rows, {n_miss} missed targets, {len(errors)} failed units -> {args.out_md}, {args.out_json}", file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
