#!/usr/bin/python3
"""Hole detection alone on the completion benchmark's cases: what becomes of each cut hole (found
as a hole, as a border, in several loops, not found) and how many loops detection finds
elsewhere, per model; and how much of each cut hole's rim the hole loops trace ("rim whole": at
least 80% of its rim vertices within 2 local spacings of a hole loop's point, "rim missed": under
20%; runner.rim_coverage). A minute for every case, against half an hour for the whole benchmark:
the measure to iterate on while working on detection.

    /usr/bin/python3 bench/detection.py [--models ...] [--group tuning] [--radii 0.05 0.1]
        [--holes 1 3] [--seeds 1 2 3] [--jobs 2] [--json out.json]

MENDBENCH_ADDON=<checkout>/addon measures another checkout's build."""

import argparse
import json
import multiprocessing as mp
import sys
import time
from collections import defaultdict
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from mendbench import holes, mesh, methods, runner  # noqa: E402


def detect_case(task):
    name, r, count, seed, options = task
    m, truth, graph = runner._model(name)
    try:
        cut = holes.cut_holes(m, r, holes.choose_seeds(m, r, count, seed, graph), graph)
    except ValueError as exc:
        return {"task": task[:4], "error": str(exc)}
    mend = methods._import_mend()
    t = time.perf_counter()
    loops = methods.loops(mend, cut.input_positions, cut.input_normals, **options)
    seconds = time.perf_counter() - t
    filled = [lp["id"] for lp in loops if lp["kind"] == "hole"]  # what a default fill takes
    per_hole = runner.cut_hole_loops(cut, loops, filled, truth.spacing)
    for hole, covered in zip(per_hole, runner.rim_coverage(cut, loops, truth.spacing)):
        hole["rim_coverage"] = covered
    elsewhere = len(loops) - sum(len(h["loops"]) for h in per_hole)
    return {"task": task[:4], "cut_holes": per_hole, "elsewhere": elsewhere, "seconds": seconds}


def summarise(results):
    acc = defaultdict(lambda: defaultdict(int))
    for res in results:
        if "error" in res:
            continue
        a = acc[res["task"][0]]
        for hole in res["cut_holes"]:
            a["cut"] += 1
            kinds = [lp["kind"] for lp in hole["loops"]]
            a["hole"] += "hole" in kinds
            a["border only"] += bool(kinds) and "hole" not in kinds
            a["not found"] += not kinds
            a["several loops"] += len(kinds) > 1
            rim = hole.get("rim_coverage", float("nan"))
            if rim == rim:  # a rim to trace
                a["rim whole"] += rim >= 0.8
                a["rim missed"] += rim < 0.2
        a["loops elsewhere"] += res["elsewhere"]
        a["seconds"] += res["seconds"]
    cols = ["cut", "hole", "border only", "not found", "several loops", "rim whole", "rim missed", "loops elsewhere"]
    lines = ["| model | " + " | ".join(cols) + " | detect (s) |", "|" + "---|" * (len(cols) + 2)]
    total = defaultdict(int)
    for name in mesh.names():
        if name in acc:
            lines.append(f"| {name} | " + " | ".join(str(acc[name][c]) for c in cols) + f" | {acc[name]['seconds']:.1f} |")
            for c in cols:
                total[c] += acc[name][c]
    lines.append("| all | " + " | ".join(str(total[c]) for c in cols) + " | |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--models", nargs="+", choices=list(mesh.MODELS))
    ap.add_argument("--group", nargs="+", choices=mesh.GROUPS)
    ap.add_argument("--radii", nargs="+", type=float, default=[0.05, 0.1])
    ap.add_argument("--holes", nargs="+", type=int, default=[1, 3])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    ap.add_argument("--jobs", type=int, default=None)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--options", type=json.loads, default={},
                    help="detection options as JSON, passed to mend.detect_holes (e.g. '{\"threshold\": 0.4}')")
    args = ap.parse_args(argv)
    models = args.models or [m for m in mesh.names() if not args.group or mesh.MODELS[m].group in args.group]
    tasks = [(m, r, h, s, args.options) for m in models for r in args.radii for h in args.holes for s in args.seeds]
    with mp.get_context("spawn").Pool(args.jobs) as pool:
        results = pool.map(detect_case, tasks, chunksize=3)
    print(summarise(results))
    for res in results:
        if "error" in res:
            print("not run:", res["task"], res["error"])
    if args.json:
        args.json.write_text(json.dumps(results, indent=1, default=runner._json_default))
    return 0


if __name__ == "__main__":
    sys.exit(main())
