"""One benchmark unit in this (fresh) process: `python -m bench.worker UNIT --json OUT [--quick]
[--threads T] [--scratch DIR]`. Writes {"unit", "rows", "rss_start_mb", "peak_rss_mb"} to OUT;
exit code 1 and a traceback on failure. Started by bench/__main__.py."""

from __future__ import annotations

import argparse
import sys
import traceback
from pathlib import Path

from bench.machine import write_json
from bench.measure import self_peak_rss_mb
from bench.rows import Context
from bench.units import BY_NAME


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("unit", choices=sorted(BY_NAME))
    ap.add_argument("--json", type=Path, required=True)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--scratch", type=Path, required=True)
    args = ap.parse_args(argv)
    ctx = Context(quick=args.quick, threads=args.threads, scratch=args.scratch)
    start = self_peak_rss_mb()
    try:
        rows = BY_NAME[args.unit].call(ctx)
    except Exception:  # noqa: BLE001 - reported to the harness, which goes on with the next unit
        traceback.print_exc()
        return 1
    write_json(args.json, {"unit": args.unit, "rows": rows, "rss_start_mb": start, "peak_rss_mb": self_peak_rss_mb()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
