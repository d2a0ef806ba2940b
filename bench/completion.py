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
    runner.add_case_arguments(ap, methods.METHODS, methods.DEFAULT_METHODS)
    ap.add_argument("--run", default=None, help="run folder name (default: a timestamp)")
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
