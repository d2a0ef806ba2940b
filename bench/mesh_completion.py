#!/usr/bin/python3
"""The completion benchmark on meshes (issue #25, see docs/benchmarks.md): the cloud benchmark's
holes cut as faces, filled by Mend smooth, Mend with detail (TR) and a flat fill (ear clipping
of each hole's loop, what Blender's Fill Holes gives), scored on the mesh and on the points.

    /usr/bin/python3 bench/mesh_completion.py --jobs 1          # every real model, r 0.05 and 0.1,
                                                                # 1 and 3 holes, seeds 1-3
    /usr/bin/python3 bench/mesh_completion.py --quick           # seed 1, r = 0.1, one hole
    /usr/bin/python3 bench/mesh_completion.py --group check --seeds 1 --methods mend-tr flat

Writes out/bench/<run>/results.json, results.md and one picture per case; prints the summary."""

import argparse
import datetime as dt
import json
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from mendbench import mesh, meshmethods, meshreport, meshrunner, runner  # noqa: E402

#: the models of issue #25's targets: the benchmark's real models (both halves)
REAL_GROUPS = ("tuning", "check")


def report_only(run_dir: Path, models, args) -> dict:
    """The result of a run folder (results.json, else partial.json's cases), written as results.md."""
    if (run_dir / "results.json").exists():
        result = json.loads((run_dir / "results.json").read_text())
    else:
        cases = json.loads((run_dir / "partial.json").read_text())["cases"]
        seeds = sorted({c["seed"] for c in cases})
        result = {"date": "(partial run)", "commit": "", "host": {"jobs": args.jobs or 1, "cpus": os.cpu_count()},
                  "wall_s": float("nan"), "errors": [], "cases": cases,
                  "parameters": {"models": [m for m in models if any(c["model"] == m for c in cases)],
                                 "radii": args.radii, "holes": args.holes, "seeds": seeds, "methods": args.methods}}
    (run_dir / "results.md").write_text(meshreport.full(result))
    return result


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    runner.add_case_arguments(ap, meshmethods.METHODS, meshmethods.DEFAULT_METHODS, "default: every real model")
    ap.add_argument("--run", default=None, help="run folder name (default: a timestamp and -mesh)")
    ap.add_argument("--report", metavar="RUN_DIR", default=None,
                    help="run nothing: write RUN_DIR/results.md from its results.json, or from the cases of its "
                         "partial.json (a run stopped early) with this call's parameters")
    args = ap.parse_args(argv)
    if args.quick:
        args.radii, args.holes, args.seeds = [0.1], [1], [1]
    groups = args.group or REAL_GROUPS
    models = args.models or [m for m in mesh.names() if mesh.MODELS[m].group in groups]
    run_name = args.run or dt.datetime.now().strftime("%Y%m%d-%H%M%S") + "-mesh" + ("-quick" if args.quick else "")
    out_dir = Path(args.out) / run_name
    if args.report:
        result = report_only(Path(args.report), models, args)
        print(meshreport.summary(result))
        return 0
    t = time.perf_counter()
    print(f"mesh completion benchmark -> {out_dir}", flush=True)
    result = meshrunner.run(models, args.radii, args.holes, args.seeds, args.methods, out_dir, args.jobs,
                            not args.no_pictures, args.timeout, log=lambda s: print(s, flush=True))
    (out_dir / "results.md").write_text(meshreport.full(result))
    print()
    print(meshreport.summary(result))
    print(f"wrote {out_dir / 'results.json'} and results.md ({time.perf_counter() - t:.0f} s)")
    return 1 if result["errors"] else 0


if __name__ == "__main__":
    sys.exit(main())
