"""Markdown of a mesh benchmark run (bench/mesh_completion.py): per half and per model, each
method's mesh scores against issue #25's targets and its point scores, then every case."""

from __future__ import annotations

import math
from collections import defaultdict

from . import mesh, meshmethods, targets
from .meshrunner import MEDIAN_ANGLE, MIN_ANGLE
from .report import GROUP_TITLES, _f, case_rows, header


def _ok_rows(case):
    return {r["method"]: r for r in case["methods"] if r.get("status") == "ok"}


def pooled(cases: list, method: str) -> dict:
    """A method's figures over cases: counts summed, the lowest angles, the point scores' means
    (errors in spacings S), coverage as the cloud targets judge it (lowest over (r, holes) of
    the mean over seeds)."""
    rows = [(c, _ok_rows(c).get(method)) for c in cases]
    ok = [(c, r) for c, r in rows if r is not None]
    out = {"cases": len(cases), "ran": len(ok), "failed": len(cases) - len(ok)}
    if not ok:
        return out
    ms = [r["mesh"] for _, r in ok]
    sc = [r["scores"] for _, r in ok]
    out["holes"] = sum(c["holes"] for c, _ in ok)
    out["closed"] = sum(m["holes_closed"] for m in ms)
    for key in ("open_edges_in_cut_holes", "non_manifold_edges", "inconsistent_edges", "crossing_faces",
                "patch_faces", "triangles_below_10"):
        out[key] = sum(m[key] for m in ms)
    out["non_manifold_input"] = sum(m.get("non_manifold_edges_input", 0) for m in ms)
    out["kept"] = sum(m["input_kept"] for m in ms)
    mins = [m["min_angle"] for m in ms if math.isfinite(m["min_angle"])]
    meds = [m["median_angle"] for m in ms if math.isfinite(m["median_angle"])]
    out["min_angle"] = min(mins) if mins else math.nan
    out["median_angle_lowest"] = min(meds) if meds else math.nan
    out["median_angle_mean"] = sum(meds) / len(meds) if meds else math.nan
    out["targets_met"] = sum(m["targets_met"] for m in ms)
    cov = defaultdict(list)
    for (c, _), s in zip(ok, sc):
        cov[(c["radius"], c["holes"])].append(s["coverage"])
    out["coverage_min"] = min(sum(v) / len(v) for v in cov.values())
    for key in ("mean_error", "lowpass_error"):
        vals = [s[key] / s["spacing"] for s in sc if s.get(key) is not None and math.isfinite(s[key])]
        out[key] = sum(vals) / len(vals) if vals else math.nan
    for key in ("relief_distance", "spectrum_distance"):
        vals = [s[key] for s in sc if s.get(key) is not None and math.isfinite(s[key])]
        out[key] = sum(vals) / len(vals) if vals else math.nan
    out["wall_s"] = sum(r["wall_s"] for _, r in ok) / len(ok)
    return out


MODEL_COLUMNS = ["model", "method", "cases meeting every target", "cut holes closed", "open edges in cut holes",
                 "non-manifold edges added (input's own)", "crossing patch faces", "smallest angle (lowest)",
                 "median smallest angle (lowest case)", "coverage (lowest)", "mean err / S", "low-pass / S",
                 "relief dist.", "spectrum dist.", "input kept"]


def _row(name, label, p) -> str:
    if not p.get("ran"):
        return f"| {name} | {label} | failed on {p['failed']} of {p['cases']} |" + " |" * (len(MODEL_COLUMNS) - 3)
    fail = f" ({p['failed']} failed)" if p["failed"] else ""
    return "| " + " | ".join([
        name, label, f"{p['targets_met']} of {p['cases']}{fail}", f"{p['closed']} of {p['holes']}",
        str(p["open_edges_in_cut_holes"]), f"{p['non_manifold_edges'] - p['non_manifold_input']} "
        f"({p['non_manifold_input']})", str(p["crossing_faces"]),
        _f(p["min_angle"], ".1f"), _f(p["median_angle_lowest"], ".1f"),
        _f(p["coverage_min"], ".3f"), _f(p["mean_error"]), _f(p["lowpass_error"]), _f(p["relief_distance"]),
        _f(p["spectrum_distance"]), f"{p['kept']} of {p['ran']}"]) + " |"


def model_table(result, group: str) -> str:
    by_model = defaultdict(list)
    for case in result["cases"]:
        if case["group"] == group:
            by_model[case["model"]].append(case)
    lines = ["| " + " | ".join(MODEL_COLUMNS) + " |", "|" + "---|" * len(MODEL_COLUMNS)]
    for name in mesh.names():
        if name not in by_model:
            continue
        for method in result["parameters"]["methods"]:
            lines.append(_row(name, meshmethods.METHODS[method][0], pooled(by_model[name], method)))
    return "\n".join(lines) + "\n"


def half_table(result) -> str:
    """Per half and method: the same figures over every case of the half."""
    groups = [g for g in ("tuning", "check", "procedural") if any(c["group"] == g for c in result["cases"])]
    lines = ["| " + " | ".join(["half"] + MODEL_COLUMNS[1:]) + " |", "|" + "---|" * len(MODEL_COLUMNS)]
    for g in groups:
        cases = [c for c in result["cases"] if c["group"] == g]
        for method in result["parameters"]["methods"]:
            lines.append(_row(GROUP_TITLES[g].lower(), meshmethods.METHODS[method][0], pooled(cases, method)))
    return "\n".join(lines) + "\n"


def point_targets(cases: list, relief: bool) -> dict:
    """The cloud benchmark's targets (see :mod:`targets`) on the mesh fills, the flat fill in
    Poisson's place as the peer: Mend TR's coverage >= 0.95 on every (r, holes) (mean over
    seeds); low-pass error <= 1.05x the smooth patch's; with relief, relief and spectrum
    distance below the smooth patch's and the flat fill's, the RMS error under the oracle bound
    and the detail ratio in 0.8-1.25; without, mean error <= 1.05x the smooth patch's."""
    detail, smooth, peer = targets.DETAIL, targets.SMOOTH, "flat"
    cov = targets.coverage_by_case(cases, detail)
    out = {"coverage_min": min(cov.values()) if cov else math.nan}
    out["filled"] = bool(cov) and out["coverage_min"] >= targets.COVERAGE_MIN
    d, s, _ = targets.paired(cases, "lowpass_error", detail, smooth)
    out["lowpass_vs_smooth"] = d / s if s and math.isfinite(s) and s > 0 else math.nan
    d, s, _ = targets.paired(cases, "mean_error", detail, smooth)
    out["error_vs_smooth"] = d / s if s and math.isfinite(s) and s > 0 else math.nan
    below = True
    for field in ("relief_distance", "spectrum_distance"):
        d_s, s_ref, _ = targets.paired(cases, field, detail, smooth)
        d_p, p_ref, _ = targets.paired(cases, field, detail, peer)
        out[field] = (d_s, s_ref, p_ref)
        below &= all(math.isfinite(x) for x in (d_s, s_ref, d_p, p_ref)) and d_s < s_ref and d_p < p_ref
    rms = [(_ok_rows(c)[detail]["scores"]["rms_error"], targets.oracle_bound(c)) for c in cases
           if detail in _ok_rows(c) and math.isfinite(targets.oracle_bound(c))
           and math.isfinite(_ok_rows(c)[detail]["scores"]["rms_error"])]
    out["rms_vs_bound"] = (sum(a for a, _ in rms) / sum(b for _, b in rms)) if rms else math.nan
    lowpass_ok = math.isfinite(out["lowpass_vs_smooth"]) and out["lowpass_vs_smooth"] <= targets.LOWPASS_MAX
    out["detail_ratio"] = targets._geomean([_ok_rows(c)[detail]["scores"].get("detail_ratio") for c in cases
                                            if detail in _ok_rows(c)])
    if relief:
        out["detail_ok"] = (lowpass_ok and below and math.isfinite(out["rms_vs_bound"]) and out["rms_vs_bound"] < 1.0
                            and targets.in_detail_range(out["detail_ratio"]))
    else:
        out["detail_ok"] = (lowpass_ok and math.isfinite(out["error_vs_smooth"])
                            and out["error_vs_smooth"] <= targets.NO_RELIEF_ERROR_MAX)
    return out


POINT_COLUMNS = ["model", "relief", "coverage TR (lowest)", "low-pass TR / smooth", "err TR / smooth",
                 "relief dist. TR (smooth, flat)", "spectrum dist. TR (smooth, flat)", "RMS TR / oracle bound",
                 "detail ratio TR", "targets: filled, detail"]


def point_table(result, group: str) -> str:
    """Per model, the cloud benchmark's coverage and detail targets on the mesh fills."""
    by_model = defaultdict(list)
    for case in result["cases"]:
        if case["group"] == group:
            by_model[case["model"]].append(case)
    lines = ["| " + " | ".join(POINT_COLUMNS) + " |", "|" + "---|" * len(POINT_COLUMNS)]
    for name in mesh.names():
        if name not in by_model:
            continue
        relief = mesh.MODELS[name].relief
        t = point_targets(by_model[name], relief)
        rd, sd = t["relief_distance"], t["spectrum_distance"]
        lines.append("| " + " | ".join([
            name, "yes" if relief else "no", _f(t["coverage_min"], ".3f"), _f(t["lowpass_vs_smooth"]) + "x",
            _f(t["error_vs_smooth"]) + "x", f"{_f(rd[0])} ({_f(rd[1])}, {_f(rd[2])})",
            f"{_f(sd[0])} ({_f(sd[1])}, {_f(sd[2])})", _f(t["rms_vs_bound"]), _f(t["detail_ratio"]),
            f"{'yes' if t['filled'] else '**no**'}, {'yes' if t['detail_ok'] else '**no**'}"]) + " |")
    return "\n".join(lines) + "\n"


CASE_COLUMNS = ["model", "r", "holes", "seed", "method", "closed", "open", "non-manifold (input's)", "crossing",
                "min angle",
                "median angle", "targets", "coverage", "mean err / S", "patch faces", "other new faces", "time (s)"]


def _case_cells(case, row) -> list:
    m, s = row["mesh"], row["scores"]
    return [row["label"], f"{m['holes_closed']}/{case['holes']}", str(m["open_edges_in_cut_holes"]),
            f"{m['non_manifold_edges']} ({m.get('non_manifold_edges_input', 0)})", str(m["crossing_faces"]),
            _f(m["min_angle"], ".1f"),
            _f(m["median_angle"], ".1f"), "yes" if m["targets_met"] else "no", _f(s["coverage"], ".3f"),
            _f(s["mean_error"] / s["spacing"]), str(m["patch_faces"]), str(m["other_new_faces"]),
            _f(row["wall_s"])]


def case_table(result) -> str:
    return case_rows(result, CASE_COLUMNS, _case_cells, lambda row: f"{row['status']}: {row.get('message', '')}")


def summary(result) -> str:
    parts = [header(result), "",
             f"Targets (issue #25, per case): every cut hole closed (0 open edges in it), 0 non-manifold edges "
             f"added (the input's own, a model's defects, are counted apart), "
             f"0 patch faces crossing the mesh, the patch triangles' smallest angle >= {MIN_ANGLE:g} degrees and "
             f"the median of their smallest angles >= {MEDIAN_ANGLE:g}; coverage >= {targets.COVERAGE_MIN} "
             f"as for clouds. Errors in spacings S; the flat fill's point scores are on points sampled on its "
             f"triangles at spacing S.", "",
             "Per half:", "", half_table(result)]
    for group in ("tuning", "check", "procedural"):
        if any(c["group"] == group for c in result["cases"]):
            parts += [f"{GROUP_TITLES[group]}, per model:", "", model_table(result, group),
                      f"{GROUP_TITLES[group]}, the cloud benchmark's coverage and detail targets (the flat fill "
                      f"as the peer in Poisson's place; pooled over the model's cases):", "",
                      point_table(result, group)]
    if result.get("errors"):
        parts += ["Tasks that failed:", ""] + [f"- {e['task']['model']} r={e['task']['radius']:g} "
                                               f"holes={e['task']['holes']} seed={e['task']['seed']}: {e['error']}"
                                               for e in result["errors"]] + [""]
    return "\n".join(parts)


def full(result) -> str:
    return summary(result) + "\nEvery case:\n\n" + case_table(result)
