#!/usr/bin/python3
"""Regenerates the README's benchmark results from the latest run of bench/completion.py.

    /usr/bin/python3 bench/update_readme.py [--json out/bench/<run>/results.json]
        [--readme README.md] [--pictures bench/results] [--print]

Only the text between ``<!-- results:begin -->`` and ``<!-- results:end -->`` is rewritten;
without those markers (or with --print) the section is printed instead. The pictures the
section shows (one per model) and the run's results.json / results.md are copied to
``--pictures`` (default bench/results/, tracked, unlike out/) so the README's links work."""

import argparse
import json
import math
import shutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))

from mendbench import runner, targets  # noqa: E402

BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"

PROTOCOL = """\
Protocol (`bench/mendbench`): each complete mesh (the glmark2 bunny; a rippled plane, a
bumpy, rippled sphere and a rippled torus with known amplitudes) is scaled into the unit box (largest side 1) and
rounded to float32; every vertex within edge-path (Dijkstra) distance r of seeded centres
is removed (centres at least 2r from a border and 3r apart; edge paths overestimate the
geodesic distance by a few percent); the rest, with area-weighted vertex normals, is the
input. Each method runs in its own process. Only added points whose nearest true vertex is a
removed one are scored (`outside` counts the rest): error = exact point-to-triangle distance
to the true mesh in box units (max, mean; also x1e-4 / x1e-5 like the paper's Table 2);
mean err (area) = the same mean weighted by the surface area each point stands for (its
distance to its 8th nearest neighbour among input and added points, squared), so that a
method whose points crowd the rim (Poisson's vertices) is not averaged towards the rim;
coverage = fraction of removed vertices with an added point within 2 spacings (spacing = mean
nearest-neighbour distance of the input); density = added / removed; detail = RMS residual
of local quadrics (PCA frame, radius 5 spacings, fitted to the added points only) at added
points farther than 2 spacings from the input, over the same for the removed true vertices
(1 = as rough as the truth, about 0 = smooth); lost/moved = input rows missing or not bit-identical in the output's first N rows;
time = wall time of the call; peak MB = the child process's peak RSS (ru_maxrss, includes
the interpreter and numpy). `truth` returns the removed vertices themselves (scores 0 / 1 / 1)."""


TARGETS_NOTE = ("The detail synthesis issue's targets per model (detail ratio in 0.8-1.25, mean error "
                "no worse than smooth's and Poisson's): detail = geometric mean over the model's cases, "
                "error = mean over them against smooth's and Poisson's over the same cases "
                "(`bench/mendbench/targets.py`):")


def summary(result) -> str:
    """Per method over all cases: geometric mean of its mean error over Poisson's (by point and
    by area), cases with the detail ratio in 0.8-1.25, lowest coverage."""

    def log_ratio(value, reference):
        # a case where nothing was added has no error to compare (its coverage shows it)
        ratio = (value or math.nan) / (reference or math.nan)
        return math.log(ratio) if math.isfinite(ratio) else None

    per = {}
    for case in result["cases"]:
        rows = {r["method"]: r for r in case["methods"] if r.get("status") == "ok"}
        poisson = rows.get("poisson")
        for name, row in rows.items():
            if name in ("truth", "poisson") or poisson is None:
                continue
            s, ps = row["scores"], poisson["scores"]
            entry = per.setdefault(row["label"], {"point": [], "area": [], "detail": 0, "cases": 0, "coverage": 1.0})
            for key, field in (("point", "mean_error"), ("area", "mean_error_area")):
                logged = log_ratio(s.get(field), ps.get(field))
                if logged is not None:
                    entry[key].append(logged)
            entry["detail"] += targets.in_detail_range(s["detail_ratio"])
            entry["cases"] += 1
            entry["coverage"] = min(entry["coverage"], s["coverage"])
    if not per:
        return ""
    lines = ["| method | mean err / Poisson's (geometric mean) | by area | detail in 0.8-1.25 | lowest coverage |",
             "|---|---|---|---|---|"]

    def geometric(logs, cases):
        if not logs:
            return "-"
        text = f"{math.exp(sum(logs) / len(logs)):.2f}x"
        return text if len(logs) == cases else f"{text} ({len(logs)} of {cases} cases added points)"

    for label, e in per.items():
        lines.append(f"| {label} | {geometric(e['point'], e['cases'])} | {geometric(e['area'], e['cases'])} | "
                     f"{e['detail']} of {e['cases']} | {e['coverage']:.3f} |")
    return "\n".join(lines) + "\n"


def latest_json(root: Path) -> Path:
    runs = sorted(root.glob("*/results.json"), key=lambda p: p.stat().st_mtime)
    if not runs:
        raise SystemExit(f"no results.json under {root}; run bench/completion.py first")
    return runs[-1]


def pick_pictures(result):
    """One picture per model: the largest radius with a single hole (else the first case)."""
    chosen = {}
    for case in result["cases"]:
        if not case.get("picture"):
            continue
        key = (case["holes"] == 1, case["radius"])
        if case["model"] not in chosen or key > chosen[case["model"]][0]:
            chosen[case["model"]] = (key, case)
    return [c for _, c in chosen.values()]


def section(result, json_path: Path, pictures_dir: Path | None, readme_dir: Path) -> str:
    p = result["parameters"]
    avail = result.get("availability", {})
    missing = [f"`{m}` ({a['reason']})" for m, a in avail.items() if not a["available"]]
    lines = [
        "",
        f"Run {result['date']} at commit `{result.get('commit') or '?'}` on "
        f"{result['host']['cpus']} CPUs, {result['wall_s']:.0f} s: models {', '.join(p['models'])}; "
        f"r = {', '.join(f'{r:g}' for r in p['radii'])}; holes = "
        f"{', '.join(map(str, p['holes']))}; seed {p['seed']}. "
        f"Regenerate: `/usr/bin/python3 bench/completion.py && /usr/bin/python3 bench/update_readme.py`.",
        "",
    ]
    if missing:
        lines += ["Not available in this run: " + "; ".join(missing) + ".", ""]
    lines += [summary(result)]
    per_model = targets.table([result])
    if per_model:
        lines += [TARGETS_NOTE, "", per_model]
    lines += [runner.markdown_table(result)]
    stages = runner.stage_table(result)
    if stages:
        lines += [runner.STAGE_NOTE, "", stages]
    lines += [PROTOCOL, ""]
    shown = pick_pictures(result)
    if shown:
        lines.append("Pictures (close-up of a hole, seen from outside: holed input, truth with the "
                     "removed vertices in orange, each fill with its added points in orange, then "
                     "each fill's error on a viridis scale from 0 to the largest error of the "
                     "case):")
        lines.append("")
        for case in shown:
            src = json_path.parent / case["picture"]
            if pictures_dir is not None:
                pictures_dir.mkdir(parents=True, exist_ok=True)
                dst = pictures_dir / case["picture"]
                shutil.copyfile(src, dst)
            else:
                dst = src
            try:
                rel = dst.resolve().relative_to(readme_dir.resolve())
            except ValueError:
                rel = dst
            lines.append(f"![{case['model']} r={case['radius']:g}, {case['holes']} hole(s)]({rel})")
            lines.append("")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--out", type=Path, default=REPO / "out" / "bench",
                    help="where runs are looked for when --json is not given")
    ap.add_argument("--readme", type=Path, default=REPO / "README.md")
    ap.add_argument("--pictures", type=Path, default=HERE / "results",
                    help="copy shown pictures and the run's JSON/markdown here ('' = don't)")
    ap.add_argument("--print", action="store_true", help="print the section, change nothing")
    args = ap.parse_args(argv)
    json_path = args.json or latest_json(args.out)
    result = json.loads(json_path.read_text())
    pictures = None if args.print or str(args.pictures) in ("", ".") else args.pictures
    text = section(result, json_path, pictures, args.readme.parent)
    readme = args.readme.read_text() if args.readme.exists() else ""
    if args.print or BEGIN not in readme or END not in readme or readme.index(BEGIN) > readme.index(END):
        if not args.print:
            print(f"markers {BEGIN} ... {END} not found in {args.readme}; the section:",
                  file=sys.stderr)
        print(text)
        return 0
    if pictures is not None:
        pictures.mkdir(parents=True, exist_ok=True)  # a run without pictures has not made it
        shutil.copyfile(json_path, pictures / "results.json")
        shutil.copyfile(json_path.parent / "results.md", pictures / "results.md")
    head, rest = readme.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    args.readme.write_text(head + BEGIN + "\n" + text + "\n" + END + tail)
    print(f"updated {args.readme} from {json_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
