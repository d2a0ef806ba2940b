#!/usr/bin/python3
"""The completion benchmark against ground truth (see docs/benchmarks.md).

    /usr/bin/python3 bench/completion.py                 # the full run: every model, r 0.05 and 0.1,
                                                         # 1 and 3 holes, seeds 1-3 (under 30 min)
    /usr/bin/python3 bench/completion.py --quick         # seed 1, r = 0.1, one hole (under 5 min)
    /usr/bin/python3 bench/completion.py --group check --seeds 2 --methods mend-smooth poisson

Writes out/bench/<run>/results.json, results.md and one picture per case; prints the summary.
`bench/update_readme.py` then puts the summary into the README and the run into bench/results/."""

import argparse
import datetime as dt
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from mendbench import mesh, methods, report, runner  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--models", nargs="+", choices=list(mesh.MODELS), help="default: every model")
    ap.add_argument("--group", nargs="+", choices=mesh.GROUPS, help="only the models of these groups")
    ap.add_argument("--radii", nargs="+", type=float, default=[0.05, 0.1])
    ap.add_argument("--holes", nargs="+", type=int, default=[1, 3])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3], help="seeds of the hole centres")
    ap.add_argument("--quick", action="store_true", help="the quick subset: seed 1, r = 0.1, one hole")
    ap.add_argument("--methods", nargs="+", default=methods.DEFAULT_METHODS, choices=list(methods.METHODS))
    ap.add_argument("--jobs", type=int, default=None, help="worker processes (default: one per CPU)")
    ap.add_argument("--out", default=str(HERE.parent / "out" / "bench"))
    ap.add_argument("--run", default=None, help="run folder name (default: a timestamp)")
    ap.add_argument("--no-pictures", action="store_true")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per method call")
    ap.add_argument("--no-cache", action="store_true",
                    help="run Poisson on every case even when the same call is in out/bench/cache (its output "
                         "depends on the input and Open3D only)")
    args = ap.parse_args(argv)
    if args.quick:
        args.radii, args.holes, args.seeds = [0.1], [1], [1]
    models = args.models or [m for m in mesh.names() if not args.group or mesh.MODELS[m].group in args.group]
    run_name = args.run or dt.datetime.now().strftime("%Y%m%d-%H%M%S") + ("-quick" if args.quick else "")
    out_dir = Path(args.out) / run_name
    t = time.perf_counter()
    print(f"completion benchmark -> {out_dir}", flush=True)
    result = runner.run(models, args.radii, args.holes, args.seeds, args.methods, out_dir, args.jobs,
                        not args.no_pictures, args.timeout, log=lambda s: print(s, flush=True),
                        cache=None if args.no_cache else Path(args.out) / "cache")
    (out_dir / "results.md").write_text(report.full(result))
    print()
    print(report.summary(result))
    print(f"wrote {out_dir / 'results.json'} and results.md ({time.perf_counter() - t:.0f} s)")
    return 1 if result["errors"] else 0


if __name__ == "__main__":
    sys.exit(main())
