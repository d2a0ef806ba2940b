#!/usr/bin/python3
"""Puts a run of bench/completion.py into the README and into bench/results/.

    /usr/bin/python3 bench/update_readme.py [--json out/bench/<run>/results.json]
        [--readme README.md] [--results bench/results] [--print]

Only the text between ``<!-- results:begin -->`` and ``<!-- results:end -->`` is rewritten (the
summary of :func:`mendbench.report.summary`); without those markers, or with --print, the section
is printed instead. The run's results.json and results.md and one picture per model (r = 0.1,
one hole, the lowest seed, else the model's first case) are copied to ``--results`` (tracked,
unlike out/). Without --json the newest run under out/bench is taken."""

import argparse
import json
import shutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))

from mendbench import report  # noqa: E402

BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"


def latest_json(root: Path) -> Path:
    runs = sorted(root.glob("*/results.json"), key=lambda p: p.stat().st_mtime)
    if not runs:
        raise SystemExit(f"no results.json under {root}; run bench/completion.py first")
    return runs[-1]


def pick_pictures(result) -> list:
    """One case per model with a picture: r = 0.1 with one hole at the lowest seed if there is
    one, else the model's first case with a picture."""
    chosen = {}
    for case in result["cases"]:
        if not case.get("picture"):
            continue
        key = (case["radius"] == 0.1 and case["holes"] == 1, -case["seed"])
        if case["model"] not in chosen or key > chosen[case["model"]][0]:
            chosen[case["model"]] = (key, case)
    return [c for _, c in chosen.values()]


def copy_run(result, json_path: Path, results_dir: Path) -> list:
    """results.json, results.md and the chosen pictures into ``results_dir`` (pictures of an
    earlier run are removed). Returns the copied pictures' names."""
    results_dir.mkdir(parents=True, exist_ok=True)
    for old in results_dir.glob("*.png"):
        old.unlink()
    shutil.copyfile(json_path, results_dir / "results.json")
    md = json_path.parent / "results.md"
    (results_dir / "results.md").write_text(md.read_text() if md.exists() else report.full(result))
    names = []
    for case in pick_pictures(result):
        src = json_path.parent / case["picture"]
        if src.exists():
            shutil.copyfile(src, results_dir / case["picture"])
            names.append(case["picture"])
    return names


def section(result, pictures: list, results_dir: Path, readme_dir: Path) -> str:
    try:
        rel = results_dir.resolve().relative_to(readme_dir.resolve())
    except ValueError:
        rel = results_dir
    lines = ["", report.summary(result),
             f"Every case, with every score: [`{rel}/results.md`]({rel}/results.md) (data: `{rel}/results.json`)."]
    if pictures:
        lines += ["", "One case per model (holed input, truth with the removed vertices in orange, each fill "
                      "with its added points in orange, then each fill's error from 0 to the case's largest): "
                  + ", ".join(f"[{Path(p).stem}]({rel}/{p})" for p in pictures) + "."]
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--out", type=Path, default=REPO / "out" / "bench",
                    help="where runs are looked for when --json is not given")
    ap.add_argument("--readme", type=Path, default=REPO / "README.md")
    ap.add_argument("--results", type=Path, default=HERE / "results")
    ap.add_argument("--print", action="store_true", help="print the section, change nothing")
    args = ap.parse_args(argv)
    json_path = args.json or latest_json(args.out)
    result = json.loads(json_path.read_text())
    readme = args.readme.read_text() if args.readme.exists() else ""
    has_markers = BEGIN in readme and END in readme and readme.index(BEGIN) < readme.index(END)
    if args.print or not has_markers:
        if not args.print:
            print(f"markers {BEGIN} ... {END} not found in {args.readme}; the section:", file=sys.stderr)
        print(section(result, [p["picture"] for p in pick_pictures(result)], args.results, args.readme.parent))
        return 0
    pictures = copy_run(result, json_path, args.results)
    head, rest = readme.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    args.readme.write_text(head + BEGIN + "\n" + section(result, pictures, args.results, args.readme.parent) + END + tail)
    print(f"updated {args.readme} and {args.results} from {json_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
