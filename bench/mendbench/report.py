"""Markdown of a benchmark run: the targets per model and per half, the calibrations, what
detection does with the models' own openings and with the cut holes, and every case."""

from __future__ import annotations

import math
from collections import defaultdict

from . import mesh, methods, targets

GROUP_TITLES = {"tuning": "Tuning half", "check": "Check half", "procedural": "Procedural shapes"}


def _f(x, spec=".2f", none="-"):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return none
    return format(x, spec)


def _yes(flag):
    return "yes" if flag else "**no**"


def header(result) -> str:
    p = result["parameters"]
    return (f"Run {result['date']} at commit `{result.get('commit') or '?'}`, {result['host']['jobs']} workers on "
            f"{result['host']['cpus']} CPUs, {result['wall_s'] / 60:.1f} min: {len(result['cases'])} cases "
            f"({len(p['models'])} models; r = {', '.join(f'{r:g}' for r in p['radii'])}; holes = "
            f"{', '.join(map(str, p['holes']))}; seeds {', '.join(map(str, p['seeds']))}); methods "
            f"{', '.join(p['methods'])}.")


VERDICT_COLUMNS = ["model", "kind", "relief", "cases", "coverage (lowest case)", "smooth / Poisson err",
                   "low-pass TR / smooth", "relief dist. TR, smooth, Poisson", "spectrum dist. TR, smooth, Poisson",
                   "RMS TR / oracle bound", "err TR / smooth", "detail ratio", "phantom", "targets: filled, border, detail"]


def verdict_table(models: dict, group: str) -> str:
    lines = ["| " + " | ".join(VERDICT_COLUMNS) + " |", "|" + "---|" * len(VERDICT_COLUMNS)]
    for name, v in models.items():
        if v["group"] != group:
            continue
        border = _yes(v["border_kept"]) + f" ({v['beyond_border']} beyond)" if v["sheet"] else "-"
        ratio_bound = v["rms_detail"] / v["oracle_bound"] if v["oracle_bound"] else math.nan
        lines.append("| " + " | ".join([
            name, v["kind"], "yes" if v["relief"] else "no", str(v["cases"]),
            f"{_f(v['coverage_min'], '.3f')} (smooth {_f(v['coverage_smooth_min'], '.3f')})",
            _f(v["smooth_vs_poisson"], ".2f") + "x", _f(v["lowpass_vs_smooth"], ".2f") + "x",
            f"{_f(v['relief_detail'])}, {_f(v['relief_smooth'])}, {_f(v['relief_poisson'])}",
            f"{_f(v['spectrum_detail'])}, {_f(v['spectrum_smooth'])}, {_f(v['spectrum_poisson'])}",
            _f(ratio_bound, ".2f"), _f(v["error_vs_smooth"], ".2f") + "x", _f(v["detail_ratio"]),
            f"{v['phantom']} of {v['away']}",
            f"{_yes(v['filled'])}, {border}, {_yes(v['detail_ok'])}",
        ]) + " |")
    return "\n".join(lines) + "\n"


def targets_table(models: dict) -> str:
    """The targets, one row each, with the halves side by side: how many models meet each."""
    groups = [g for g in ("tuning", "check", "procedural") if any(v["group"] == g for v in models.values())]
    halves = {g: targets.half_summary(models, g) for g in groups}

    def cell(g, key):
        h = halves[g]
        if key == "filled":
            return f"{h['filled']} of {h['models']}"
        if key == "border":
            kept, sheets = h["border_kept"]
            return f"{kept} of {sheets}" if sheets else "-"
        if key == "smooth":
            at_most, rated = h["smooth_at_most_poisson"]
            share = f"{100 * at_most / rated:.0f}%" if rated else "-"
            return f"{at_most} of {rated} ({share}); worst {_f(h['smooth_worst'])}x"
        if key == "relief":
            return f"{h['detail_ok_relief']} of {h['relief_models']}" if h["relief_models"] else "-"
        if key == "plain":
            n = h["models"] - h["relief_models"]
            return f"{h['detail_ok_plain']} of {n}" if n else "-"
        if key == "shape":
            holds, rated = h["holds_shape"]
            return f"{holds} of {rated}"
        if key == "dense":
            dense, patches = h["dense_patches"]
            return f"{dense} of {patches}"
        return str(h["phantom"])

    rows = [("filled: coverage >= 0.95 on every case (mean over seeds)", "filled"),
            ("border kept: no point beyond an open sheet's border", "border"),
            ("smooth patch: mean error <= Poisson's on >= 80% of models, never > 1.2x", "smooth"),
            ("smooth patch in large holes (deeper than 6 S): error deep <= 1.5x at half depth", "shape"),
            ("detail, models with relief: low-pass <= 1.05x smooth's; relief and spectrum distance below "
             "smooth's and Poisson's; RMS under the oracle bound; detail ratio 0.8-1.25", "relief"),
            ("detail, models without relief: low-pass and mean error <= 1.05x smooth's", "plain"),
            ("phantom points (away from the cut holes, > 2 S off the surface; target 0)", "phantom"),
            ("patches with over 1.5x the points their area calls for at the density around them (target 0)",
             "dense")]
    lines = ["| target | " + " | ".join(GROUP_TITLES[g].lower() for g in groups) + " |",
             "|---|" + "---|" * len(groups)]
    for title, key in rows:
        lines.append(f"| {title} | " + " | ".join(cell(g, key) for g in groups) + " |")
    return "\n".join(lines) + "\n"


CALIBRATION_FIELDS = [("coverage", "coverage", ".3f"), ("mean_error", "mean err / S", ".3f"),
                      ("rms_error", "RMS err / S", ".3f"), ("lowpass_error", "low-pass / S", ".3f"),
                      ("relief_distance", "relief dist.", ".3f"), ("spectrum_distance", "spectrum dist.", ".3f"),
                      ("detail_ratio", "detail ratio", ".3f"), ("f_score", "F-score", ".3f")]
_IN_SPACINGS = {"mean_error", "rms_error", "lowpass_error"}


def depth_table(models: dict, group: str) -> str:
    """Per model, the smooth patch's and Poisson's mean error (in S) by depth: in bands of
    distance to the input, and in the large holes at half depth and deep (metrics.depth_profile)."""
    bands = ["0-2", "2-4", "4-8", "8+"]
    head = (["model", "large-hole cases", "smooth: half depth, deep (ratio)", "Poisson: half depth, deep (ratio)"]
            + [f"smooth / Poisson, {b} S" for b in bands])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, v in models.items():
        if v["group"] != group:
            continue

        def profile(key):
            return (f"{_f(v[f'half_depth_{key}'])}, {_f(v[f'deep_{key}'])} ({_f(v[f'deep_ratio_{key}'])}x)"
                    if targets._finite(v[f"half_depth_{key}"]) else "-")

        smooth, poisson = v["by_depth_smooth"], v["by_depth_poisson"]
        cells = [name, str(v["large_hole_cases"]), profile("smooth"), profile("poisson")]
        for i in range(len(bands)):
            a = smooth[i] if i < len(smooth) else math.nan
            b = poisson[i] if i < len(poisson) else math.nan
            cells.append(f"{_f(a)} / {_f(b)}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def calibration_table(result) -> str:
    """Mean over every case of each score, for the calibrations and the methods (errors in
    spacings). The last columns: the RMS error over the case's oracle bound, and the RMS error
    in the hole's core over sqrt(2) sigma, sigma the true core relief's standard deviation:
    the error of relief of the right distribution and independent phase on a perfect base
    (the shuffled truth's: about 1)."""
    acc = defaultdict(lambda: defaultdict(list))
    for case in result["cases"]:
        bound = targets.oracle_bound(case)
        for row in case["methods"]:
            if row.get("status") != "ok":
                continue
            s = row["scores"]
            for field, _, _ in CALIBRATION_FIELDS:
                value = s.get(field)
                if value is not None and math.isfinite(value):
                    acc[row["label"]][field].append(value / s["spacing"] if field in _IN_SPACINGS else value)
            if math.isfinite(bound) and bound > 0 and math.isfinite(s.get("rms_error", math.nan)):
                acc[row["label"]]["bound"].append(s["rms_error"] / bound)
            sigma = s.get("relief_true_std", math.nan)
            if math.isfinite(sigma) and sigma > 0 and math.isfinite(s.get("rms_error_core", math.nan)):
                acc[row["label"]]["sigma"].append(s["rms_error_core"] / (math.sqrt(2.0) * sigma))
    head = ["method"] + [t for _, t, _ in CALIBRATION_FIELDS] + ["RMS / oracle bound", "core RMS / (sqrt 2 sigma)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for label, fields in acc.items():
        cells = [label] + [_f(sum(fields[f]) / len(fields[f]), spec) if fields[f] else "-" for f, _, spec in CALIBRATION_FIELDS]
        cells += [_f(sum(fields[k]) / len(fields[k])) if fields[k] else "-" for k in ("bound", "sigma")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def openings_table(result) -> str:
    """The models' own openings and what detection, on the complete cloud, makes of them."""
    lines = ["| model | own openings (boundary edges) | detection on the complete cloud: kind (reason) | other loops found |",
             "|---|---|---|---|"]
    for o in result.get("openings", []):
        found = []
        for op in o["openings"]:
            got = "; ".join(f"{f['kind']} ({f['reason']}, {f['points']} points)" for f in op["found"]) or "not found"
            found.append(f"{op['edges']} edges: {got}")
        kinds = defaultdict(int)
        for lp in o["other_loops"]:
            kinds[lp["kind"]] += 1
        others = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items())) or "none"
        lines.append(f"| {o['model']} | {len(o['openings']) or 'none'} | {'<br>'.join(found) or '-'} | {others} |")
    return "\n".join(lines) + "\n"


def detection_table(result) -> str:
    """Per model: what became of the cut holes in detection (found as a hole and filled, found
    as a border, in several loops, not found); "no gap": cut holes that left no gap wider than
    the input's own sampling there (nothing to fill, see metrics.to_cover)."""
    acc = defaultdict(lambda: defaultdict(int))
    for case in result["cases"]:
        det = case.get("detection")
        if not det:
            continue
        a = acc[case["model"]]
        tr = next((r["scores"] for r in case["methods"] if r["method"] == targets.DETAIL and r.get("status") == "ok"), {})
        gaps = tr.get("gap_per_hole", [True] * len(det["cut_holes"]))
        for hole, gap in zip(det["cut_holes"], gaps):
            a["cut"] += 1
            a["no gap"] += not gap
            kinds = [lp["kind"] for lp in hole["loops"]]
            if not kinds:
                a["not found"] += 1
            elif any(lp["filled"] for lp in hole["loops"]):
                a["filled"] += 1
            elif "border" in kinds:
                a["border"] += 1
            else:
                a["found, not filled"] += 1
            if len(kinds) > 1:
                a["several loops"] += 1
        a["loops elsewhere"] += det["loops"] - sum(len(h["loops"]) for h in det["cut_holes"])
    cols = ["cut", "no gap", "filled", "border", "found, not filled", "not found", "several loops", "loops elsewhere"]
    lines = ["| model | " + " | ".join(cols) + " |", "|" + "---|" * (len(cols) + 1)]
    for name in mesh.names():
        if name in acc:
            lines.append(f"| {name} | " + " | ".join(str(acc[name][c]) for c in cols) + " |")
    return "\n".join(lines) + "\n"


CASE_COLUMNS = ["model", "r", "holes", "seed", "method", "coverage", "mean err", "mean err (area)", "RMS err",
                "max err", "low-pass", "relief dist.", "spectrum dist.", "detail", "F", "density", "away / phantom",
                "beyond border", "lost/moved", "time (s)", "peak MB"]


def case_rows(result, columns: list, cells, failure) -> str:
    """A table of every method row of every case: model, r, holes, seed, then cells(case, row)
    (the method's label first) for a row that ran, or its label and failure(row) for one that
    did not."""
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for case in result["cases"]:
        base = [case["model"], f"{case['radius']:g}", str(case["holes"]), str(case["seed"])]
        for row in case["methods"]:
            if row.get("status") != "ok":
                lines.append("| " + " | ".join(base + [row["label"], failure(row)] + [""] * (len(columns) - 6)) + " |")
                continue
            lines.append("| " + " | ".join(base + cells(case, row)) + " |")
    return "\n".join(lines) + "\n"


def _case_cells(case, row) -> list:
    s = row["scores"]
    away = "-" if s.get("away") is None else f"{s['away']} / {s['phantom']}"
    return [row["label"], _f(s["coverage"], ".3f"), _f(s["mean_error"], ".2e"), _f(s["mean_error_area"], ".2e"),
            _f(s["rms_error"], ".2e"), _f(s["max_error"], ".2e"), _f(s["lowpass_error"], ".2e"),
            _f(s["relief_distance"]), _f(s["spectrum_distance"]), _f(s["detail_ratio"]), _f(s["f_score"]),
            _f(s["density_ratio"]), away, _f(s.get("beyond_border"), "d"), f"{s['lost']}/{s['moved']}",
            _f(row["wall_s"]), _f(row.get("peak_rss_mb"), ".0f")]


def case_table(result) -> str:
    return case_rows(result, CASE_COLUMNS, _case_cells, lambda row: row.get("status", "?"))


def time_line(result) -> str:
    acc, cached = defaultdict(list), 0
    for case in result["cases"]:
        for row in case["methods"]:
            if row.get("status") == "ok" and methods.METHODS.get(row["method"], ("", "oracle"))[1] != "oracle":
                acc[row["label"]].append(row["wall_s"])
                cached += bool(row.get("cached"))
    text = "Mean time per call: " + ", ".join(f"{k} {sum(v) / len(v):.2f} s" for k, v in acc.items()) + "."
    if cached:
        text += (f" {cached} Poisson calls came from the cache of earlier runs (the same input and Open3D "
                 f"version; their time is the original call's).")
    return text


def errors_section(result) -> str:
    if not result.get("errors"):
        return ""
    lines = ["Tasks that failed:", ""]
    for e in result["errors"]:
        t = e["task"]
        lines.append(f"- {t['model']} {t.get('radius', '')} {t.get('holes', '')} {t.get('seed', '')}: {e['error']}")
    return "\n".join(lines) + "\n"


def summary(result) -> str:
    """The README's part: the targets with the halves side by side, the verdicts per model, the
    calibrations, the openings and the cut holes' detection."""
    models = targets.per_model(result)
    parts = [header(result), "", targets_table(models)]
    for group in ("tuning", "check", "procedural"):
        if any(v["group"] == group for v in models.values()):
            parts += [f"{GROUP_TITLES[group]}, per model (pooled over every case of the model; TR = Mend's "
                      f"default fill, with trilateral detail):", "", verdict_table(models, group)]
    for group in ("tuning", "check", "procedural"):
        if any(v["group"] == group for v in models.values()):
            parts += [f"{GROUP_TITLES[group]}, the smooth patch's error by depth (mean over the cases, in S; large "
                      "holes: deeper than 6 S, half depth 0.375-0.625 of the deepest added point's distance to the "
                      "input, deep beyond 0.75):", "", depth_table(models, group)]
    parts += ["Calibration (mean over every case; errors in spacings S):", "", calibration_table(result),
              "The models' own openings:", "", openings_table(result),
              "The cut holes in detection (Mend's defaults, every case):", "", detection_table(result),
              time_line(result), ""]
    err = errors_section(result)
    if err:
        parts += [err]
    return "\n".join(parts)


def full(result) -> str:
    """results.md: the summary, then every case."""
    return summary(result) + "\nEvery case:\n\n" + case_table(result)
