#!/usr/bin/python3
"""The completion benchmark over several seeds of the hole centres (see README, "Completion
benchmark"): one small hole's detail ratio depends on where it falls, so a case is judged by its
geometric mean over the seeds.

    /usr/bin/python3 bench/completion.py --seed 2 --run seed2    # one run per seed
    /usr/bin/python3 bench/across_seeds.py out/bench/seed1/results.json out/bench/seed2/results.json ...

Prints, for each method, a line per case: the detail ratio at each seed and their geometric
mean, the mean error over Poisson's by area (geometric mean over the seeds) and the lowest
coverage. Then one summary line per method over all cases, and the issue's targets judged per
model over all the runs (mendbench.targets)."""

import argparse
import json
import math
import sys
from pathlib import Path

from mendbench import targets


def case_key(case):
    return case["model"], case["radius"], case["holes"]


def collect(results):
    """{method label: {(model, r, holes): {"detail": [...], "area": [...], "coverage": [...],
    "seeds": [...]}}}, one list entry per run that scored the case (area: log of the method's area-weighted mean error
    over Poisson's, when both are finite)."""
    table = {}
    for result in results:
        seed = result["parameters"]["seed"]
        for case in result["cases"]:
            rows = {r["method"]: r for r in case["methods"] if r.get("status") == "ok"}
            poisson = rows.get("poisson")
            for name, row in rows.items():
                if name in ("truth", "poisson"):
                    continue
                s = row["scores"]
                cases = table.setdefault(row["label"], {})
                entry = cases.setdefault(case_key(case), {"detail": [], "area": [], "coverage": [], "seeds": []})
                entry["seeds"].append(seed)
                entry["detail"].append(s["detail_ratio"])
                entry["coverage"].append(s["coverage"])
                if poisson is not None:
                    ratio = (s.get("mean_error_area") or math.nan) / (poisson["scores"].get("mean_error_area") or math.nan)
                    if math.isfinite(ratio) and ratio > 0:
                        entry["area"].append(math.log(ratio))
    return table


def geometric_mean(values):
    logs = [math.log(v) for v in values if math.isfinite(v) and v > 0]
    return math.exp(sum(logs) / len(logs)) if logs else math.nan


def report(results) -> str:
    lines = []
    for label, cases in collect(results).items():
        seeds = sorted({seed for e in cases.values() for seed in e["seeds"]})
        lines += [f"### {label} (seeds {', '.join(map(str, seeds))})", "",
                  "| model | r | holes | detail per seed | detail (geometric mean) | err / Poisson's by area | lowest coverage |",
                  "|---|---|---|---|---|---|---|"]
        kept, per_seed_in, total, area_logs = 0, 0, 0, []
        for (model, r, holes), e in sorted(cases.items()):
            mean_detail = geometric_mean(e["detail"])
            kept += targets.in_detail_range(mean_detail)
            per_seed_in += sum(targets.in_detail_range(d) for d in e["detail"])
            total += len(e["detail"])
            area_logs += e["area"]
            area = math.exp(sum(e["area"]) / len(e["area"])) if e["area"] else math.nan
            lines.append(f"| {model} | {r:g} | {holes} | {', '.join(f'{d:.2f}' for d in e['detail'])} | "
                         f"{mean_detail:.2f} | {area:.2f}x | {min(e['coverage']):.3f} |")
        area_all = math.exp(sum(area_logs) / len(area_logs)) if area_logs else math.nan
        lines += ["", f"{label}: detail in 0.8-1.25 on {kept} of {len(cases)} cases by their mean over the seeds "
                      f"({per_seed_in} of {total} single runs); error / Poisson's by area {area_all:.2f}x "
                      f"(geometric mean over all runs)", ""]
    per_model = targets.table(results)
    if per_model:
        lines += ["### Targets per model, over all the runs", "",
                  "Detail = geometric mean over the model's cases at every seed; error = mean over them, "
                  "against smooth's and Poisson's over the same cases (`bench/mendbench/targets.py`).", "",
                  per_model]
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("runs", nargs="+", help="results.json of bench/completion.py, one per seed")
    args = ap.parse_args(argv)
    results = [json.loads(Path(p).read_text()) for p in args.runs]
    print(report(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
