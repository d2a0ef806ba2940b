#!/usr/bin/python3
"""The completion benchmark against ground truth (see README, "Completion benchmark").

    /usr/bin/python3 bench/completion.py [--models bunny plane sphere] [--radii 0.05 0.1]
        [--holes 1 3] [--methods truth mend-smooth mend-tr mend-lp poisson] [--out out/bench]

Writes out/bench/<run>/results.json, results.md and one PNG per case; prints the table."""

import argparse
import datetime as dt
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from mendbench import methods, mesh, runner  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--models", nargs="+", default=list(mesh.MODELS),
                    choices=list(mesh.MODELS) + list(mesh.UNSEEN_MODELS),
                    help="default: the four measured on; cat, horse, asteroid (glmark2-data's other "
                         "meshes) are the check on models never measured on")
    ap.add_argument("--radii", nargs="+", type=float, default=[0.05, 0.1])
    ap.add_argument("--holes", nargs="+", type=int, default=[1, 3])
    ap.add_argument("--methods", nargs="+", default=methods.DEFAULT_METHODS,
                    choices=list(methods.METHODS))
    ap.add_argument("--seed", type=int, default=1, help="seed of the hole centres")
    ap.add_argument("--out", default=str(HERE.parent / "out" / "bench"))
    ap.add_argument("--run", default=None, help="run folder name (default: a timestamp)")
    ap.add_argument("--no-pictures", action="store_true")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per method call")
    args = ap.parse_args(argv)
    run_name = args.run or dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    out_dir = Path(args.out) / run_name
    t = time.perf_counter()
    print(f"completion benchmark -> {out_dir}")
    result = runner.run(args.models, args.radii, args.holes, args.methods, out_dir, args.seed,
                        not args.no_pictures, args.timeout)
    print()
    print(runner.markdown_table(result))
    print(f"wrote {out_dir / 'results.json'} and results.md ({time.perf_counter() - t:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
