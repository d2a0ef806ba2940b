#!/usr/bin/env python3
"""Speed and memory benchmark: runs build/bin/mend_bench cases, each in its own process so
that its peak memory is its own, and prints a markdown table.

    /usr/bin/python3 bench/run.py                 # the default table
    /usr/bin/python3 bench/run.py --case geometry --points 100000 1000000
    /usr/bin/python3 bench/run.py --json out/bench/speed.json
    /usr/bin/python3 bench/run.py --readme        # the default table, also into README.md

Targets (this 2-core machine): kNN(16) + normals + curvature on 1M points < 2 s; detection on
1M points with 20 holes < 3 s; 10M points detect + fill with detail < 60 s and < 100 bytes a point
(--scale); 500 tiny holes with detail at most 3x the smooth-only time (--tiny-holes).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BENCH = REPO / "build" / "bin" / "mend_bench"

# (case, points, holes) rows of the default table, and of --scale (the 10M target's growth)
DEFAULT_ROWS = [
    ("geometry", 100_000, 0),
    ("geometry", 1_000_000, 0),
    ("detect", 1_000_000, 20),
    ("detect_white", 1_000_000, 20),
    ("fill", 134_000, 1),
    ("fill", 1_000_000, 20),
    ("tiny_holes_smooth", 295_000, 500),
    ("tiny_holes", 295_000, 500),
]
# time per hole as the hole grows (the third number is the missing points), in a 1M cloud
HOLE_SIZE_ROWS = [("hole_size", 1_000_000, missing) for missing in (100, 1_000, 10_000, 100_000)]
SCALE_ROWS = [("fill", 1_000_000, 20), ("fill", 3_000_000, 20), ("fill", 10_000_000, 20)]
# 500 holes of about 3 spacings' radius in a 295k-point bumpy sphere, with and without detail: the
# per-hole overhead of the detail stage (target: with detail at most 3x the smooth-only time)
TINY_ROWS = [("tiny_holes_smooth", 295_000, 500), ("tiny_holes", 295_000, 500)]


def run_case(case: str, points: int, holes: int) -> dict:
    completed = subprocess.run([str(BENCH), case, str(points), str(holes)], capture_output=True, text=True)
    if completed.returncode != 0:
        raise RuntimeError(f"mend_bench {case} {points} failed: {completed.stderr.strip()}")
    return json.loads(completed.stdout.strip().splitlines()[-1])


def short_stage(name: str) -> str:
    return name.replace(" (sum over holes)", "*")


def table(rows: list[dict]) -> str:
    stage_names: list[str] = []
    for row in rows:
        for name in row["stages"]:
            if name not in stage_names and name != "wall":
                stage_names.append(name)
    header = ["case", "points", "holes", *[f"{short_stage(name)}" for name in stage_names], "total (s)", "peak MiB",
              "bytes/point"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        stages = [f"{row['stages'][name]:.3f}" if name in row["stages"] else "" for name in stage_names]
        per_point = row["peak_mib"] * 2**20 / max(row["points"], 1)
        lines.append(
            "| "
            + " | ".join(
                [row["case"], f"{row['points']:,}", str(row["holes"]), *stages, f"{row['total_s']:.3f}",
                 f"{row['peak_mib']:.0f}", f"{per_point:.0f}"]
            )
            + " |"
        )
    return "\n".join(lines)


def write_readme(text: str, arguments: str) -> None:
    """The table, with the date, machine and command, between <!-- speed:begin --> and
    <!-- speed:end --> in README.md."""
    readme = REPO / "README.md"
    command = "/usr/bin/python3 bench/run.py" + (f" {arguments}" if arguments else "")
    block = (f"<!-- speed:begin -->\nMeasured {datetime.date.today().isoformat()} on this {os.cpu_count()}-core machine"
             f" (`{command}`; `*` = summed over holes, which run in parallel):\n\n{text}\n<!-- speed:end -->")
    content = readme.read_text()
    updated, count = re.subn(r"<!-- speed:begin -->.*?<!-- speed:end -->", lambda _: block, content, flags=re.S)
    if count != 1:
        raise RuntimeError("README.md has no <!-- speed:begin --> ... <!-- speed:end --> block")
    readme.write_text(updated)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--case", action="append", help="case to run (repeatable); default: all default cases")
    parser.add_argument("--points", type=int, nargs="+", help="point counts (default: the case's own)")
    parser.add_argument("--holes", type=int, help="holes to cut (cases that use holes)")
    parser.add_argument("--scale", action="store_true", help="the 1M / 3M / 10M fill rows (minutes)")
    parser.add_argument("--hole-size", action="store_true", help="one hole of 100 .. 100,000 missing points in 1M")
    parser.add_argument("--tiny-holes", action="store_true",
                        help="500 tiny holes in 295k points, smooth only and with detail (minutes)")
    parser.add_argument("--json", type=Path, help="also write the rows as JSON here")
    parser.add_argument("--readme", action="store_true",
                        help="also write the table between README.md's speed markers")
    args = parser.parse_args(argv)
    if not BENCH.exists():
        print(f"{BENCH} is missing: run scripts/setup.sh first", file=sys.stderr)
        return 2
    if args.case:
        plan = [(case, points, args.holes if args.holes is not None else (0 if case == "geometry" else 20))
                for case in args.case for points in (args.points or [100_000])]
    else:
        plan = (SCALE_ROWS if args.scale else HOLE_SIZE_ROWS if args.hole_size else TINY_ROWS if args.tiny_holes
                else DEFAULT_ROWS)
    rows = []
    for case, points, holes in plan:
        rows.append(run_case(case, points, holes))
        print(f"  {case} {points:,} ({holes} holes): {rows[-1]['total_s']:.2f} s", file=sys.stderr)
    text = table(rows)
    totals = {row["case"]: row["total_s"] for row in rows if row["points"] == 295_000 and row["holes"] == 500}
    if "tiny_holes" in totals and "tiny_holes_smooth" in totals:
        text += (f"\n\n500 tiny holes: with detail {totals['tiny_holes']:.1f} s, smooth only"
                 f" {totals['tiny_holes_smooth']:.1f} s, ratio {totals['tiny_holes'] / totals['tiny_holes_smooth']:.2f}"
                 " (target at most 3)")
    print(text)
    if args.readme:
        write_readme(text, " ".join(sys.argv[1:] if argv is None else argv))
    print("\nStage times in seconds; * = summed over holes (holes run in parallel, so the sum can exceed the"
          " wall time). total = wall time of the case.")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
