"""The targets that the issues measure on the benchmark, judged per model over all of its cases
(both radii, both hole counts, every seed of the run).

Pooling: a model's score of a method is the mean over its cases; an error or a phase-free score
is compared with another method's only over the cases where both are finite (both added points
in the cut holes). Coverage is judged per case, as the mean over the seeds of that radius and
hole count, and a model meets the coverage target when every such case does.

Targets (mend-tr is Mend's default fill, "detail"; mend-smooth the smooth patch alone):
- filled: coverage >= 0.95 on every case of the model (mean over seeds), for Mend's default;
- no dense patch: no hole gets more than 1.5x the points its true area calls for at the
  density of the input around it (reported as a count over every hole, target 0);
- border kept (open sheets): no output point beyond the sheet's outer border, in any case;
- smooth: the smooth patch's mean error at most Poisson's on at least 80% of the real models,
  and never above 1.2x;
- detail: low-pass error at most 1.05x the smooth patch's; on models with relief, relief and
  spectrum distance below both the smooth patch's and Poisson's, the RMS error below the
  oracle bound sqrt(smooth RMS^2 + true relief variance), and the detail ratio (geometric mean
  over the cases) within 0.8-1.25; on models without relief, mean error at most 1.05x the
  smooth patch's;
- holds its shape: in holes deeper than the finest support (metrics.LARGE_HOLE_DEPTH) the smooth
  patch's error deep in the hole at most 1.5x its error at half depth (issue #22 item 4)."""

from __future__ import annotations

import math
from collections import defaultdict

DETAIL, SMOOTH, POISSON = "mend-tr", "mend-smooth", "poisson"
COVERAGE_MIN = 0.95
SMOOTH_SHARE, SMOOTH_MAX = 0.8, 1.2
LOWPASS_MAX, NO_RELIEF_ERROR_MAX = 1.05, 1.05
DETAIL_RATIO_RANGE = (0.8, 1.25)
DENSE_MAX = 1.5
DEEP_RATIO_MAX = 1.5  # the smooth patch's error deep in large holes over its error at half depth


def _finite(x) -> bool:
    return x is not None and isinstance(x, (int, float)) and math.isfinite(x)


def _rows(case) -> dict:
    return {r["method"]: r["scores"] for r in case["methods"] if r.get("status") == "ok"}


def _mean(values):
    values = [v for v in values if _finite(v)]
    return sum(values) / len(values) if values else math.nan


def paired(cases, field, a, b):
    """(mean of method a's field, mean of method b's) over the cases where both are finite."""
    pairs = []
    for case in cases:
        rows = _rows(case)
        if a in rows and b in rows and _finite(rows[a].get(field)) and _finite(rows[b].get(field)):
            pairs.append((rows[a][field], rows[b][field]))
    if not pairs:
        return math.nan, math.nan, 0
    return sum(p for p, _ in pairs) / len(pairs), sum(q for _, q in pairs) / len(pairs), len(pairs)


def in_detail_range(ratio) -> bool:
    """The detail ratio target of models with relief: the fill as rough as the truth, to 0.8-1.25."""
    return _finite(ratio) and DETAIL_RATIO_RANGE[0] <= ratio <= DETAIL_RATIO_RANGE[1]


def oracle_bound(case):
    """sqrt(smooth RMS^2 + true relief variance): the RMS error of the smooth patch plus relief
    of the right distribution and an unknown phase (NaN without a smooth fill)."""
    rows = _rows(case)
    smooth = rows.get(SMOOTH)
    if smooth is None or not _finite(smooth.get("rms_error")):
        return math.nan
    std = smooth.get("relief_true_std")
    return math.sqrt(smooth["rms_error"] ** 2 + (std if _finite(std) else 0.0) ** 2)


def coverage_by_case(cases, method):
    """{(radius, holes): mean coverage over the seeds} of one method (0 where it failed)."""
    acc = defaultdict(list)
    for case in cases:
        rows = _rows(case)
        acc[(case["radius"], case["holes"])].append(rows[method]["coverage"] if method in rows else 0.0)
    return {k: sum(v) / len(v) for k, v in sorted(acc.items())}


def model_summary(cases: list, relief: bool, sheet: bool) -> dict:
    """Every pooled figure and verdict of one model (see the module doc)."""
    out = {"cases": len(cases), "relief": relief, "sheet": sheet}
    cov = coverage_by_case(cases, DETAIL)
    out["coverage_by_case"] = {f"r={r:g} holes={h}": c for (r, h), c in cov.items()}
    out["coverage_min"] = min(cov.values()) if cov else math.nan
    out["coverage_smooth_min"] = min(coverage_by_case(cases, SMOOTH).values()) if cases else math.nan
    out["filled"] = bool(cov) and out["coverage_min"] >= COVERAGE_MIN
    if sheet:
        beyond = [r.get("beyond_border") for c in cases for m, r in _rows(c).items() if m in (DETAIL, SMOOTH)]
        out["beyond_border"] = sum(b for b in beyond if _finite(b))
        out["border_kept"] = out["beyond_border"] == 0
    s, p, n = paired(cases, "mean_error", SMOOTH, POISSON)
    out["smooth_vs_poisson"] = s / p if n and p > 0 else math.nan
    d, s2, _ = paired(cases, "lowpass_error", DETAIL, SMOOTH)
    out["lowpass_vs_smooth"] = d / s2 if _finite(s2) and s2 > 0 else math.nan
    out["detail_lowpass_ok"] = _finite(out["lowpass_vs_smooth"]) and out["lowpass_vs_smooth"] <= LOWPASS_MAX
    d, s2, _ = paired(cases, "mean_error", DETAIL, SMOOTH)
    out["error_vs_smooth"] = d / s2 if _finite(s2) and s2 > 0 else math.nan
    for field, key in (("relief_distance", "relief"), ("spectrum_distance", "spectrum")):
        d_s, s_ref, _ = paired(cases, field, DETAIL, SMOOTH)
        d_p, p_ref, _ = paired(cases, field, DETAIL, POISSON)
        out[f"{key}_detail"], out[f"{key}_smooth"], out[f"{key}_poisson"] = d_s, s_ref, p_ref
        out[f"{key}_below_smooth"] = _finite(d_s) and _finite(s_ref) and d_s < s_ref
        out[f"{key}_below_poisson"] = _finite(d_p) and _finite(p_ref) and d_p < p_ref
    rms = [(_rows(c)[DETAIL]["rms_error"], oracle_bound(c)) for c in cases
           if DETAIL in _rows(c) and _finite(_rows(c)[DETAIL].get("rms_error")) and _finite(oracle_bound(c))]
    out["rms_detail"] = _mean([a for a, _ in rms])
    out["oracle_bound"] = _mean([b for _, b in rms])
    out["rms_below_bound"] = bool(rms) and out["rms_detail"] < out["oracle_bound"]
    out["detail_ratio"] = _geomean([_rows(c)[DETAIL].get("detail_ratio") for c in cases if DETAIL in _rows(c)])
    if relief:
        out["detail_ok"] = (out["detail_lowpass_ok"] and out["relief_below_smooth"] and out["relief_below_poisson"]
                            and out["spectrum_below_smooth"] and out["spectrum_below_poisson"]
                            and out["rms_below_bound"] and in_detail_range(out["detail_ratio"]))
    else:
        out["detail_ok"] = (out["detail_lowpass_ok"] and _finite(out["error_vs_smooth"])
                            and out["error_vs_smooth"] <= NO_RELIEF_ERROR_MAX)
    # the smooth patch in large holes (issue #22 item 4): its error deep in them against at
    # half depth, pooled over the cases that have a large hole; the same for Poisson
    for key, method in (("smooth", SMOOTH), ("poisson", POISSON)):
        scores = [_rows(c)[method] for c in cases if method in _rows(c)]
        pairs = [(r["error_half_depth"] / r["spacing"], r["error_deep"] / r["spacing"]) for r in scores
                 if _finite(r.get("error_half_depth")) and _finite(r.get("error_deep"))]
        out[f"half_depth_{key}"] = _mean([a for a, _ in pairs])
        out[f"deep_{key}"] = _mean([b for _, b in pairs])
        h = out[f"half_depth_{key}"]
        out[f"deep_ratio_{key}"] = out[f"deep_{key}"] / h if _finite(h) and h > 0 else math.nan
        if key == "smooth":
            out["large_hole_cases"] = len(pairs)
        bands = [[b / r["spacing"] for b in r["error_by_depth"]] for r in scores if r.get("error_by_depth")]
        out[f"by_depth_{key}"] = [_mean([b[i] for b in bands]) for i in range(len(bands[0]))] if bands else []
    out["holds_shape"] = _finite(out["deep_ratio_smooth"]) and out["deep_ratio_smooth"] <= DEEP_RATIO_MAX
    for name, method in (("phantom", DETAIL), ("phantom_smooth", SMOOTH)):
        out[name] = sum(_rows(c)[method]["phantom"] for c in cases
                        if method in _rows(c) and _finite(_rows(c)[method].get("phantom")))
    out["away"] = sum(_rows(c)[DETAIL]["away"] for c in cases if DETAIL in _rows(c) and _finite(_rows(c)[DETAIL].get("away")))
    # patches with more than DENSE_MAX times the points their true area calls for at the density
    # of the input around them (issue #21); counted over every hole of every case
    local = [d for c in cases if DETAIL in _rows(c) for d in _rows(c)[DETAIL].get("density_local_per_hole", [])
             if _finite(d)]
    out["patches"], out["dense_patches"] = len(local), sum(d > DENSE_MAX for d in local)
    out["density_max"] = max((d for c in cases if DETAIL in _rows(c) for d in _rows(c)[DETAIL].get("density_per_hole", [])),
                             default=math.nan)
    return out


def _geomean(values):
    logs = [math.log(v) for v in values if _finite(v) and v > 0]
    return math.exp(sum(logs) / len(logs)) if logs else math.nan


def per_model(result: dict) -> dict:
    """{model: model_summary} for every model of a run, in the run's order."""
    from . import mesh  # noqa: PLC0415

    by_model = defaultdict(list)
    for case in result["cases"]:
        by_model[case["model"]].append(case)
    out = {}
    for name in result["parameters"]["models"]:
        if name in by_model:
            m = mesh.MODELS[name]
            out[name] = {"group": m.group, "kind": m.kind, **model_summary(by_model[name], m.relief, m.sheet)}
    return out


def half_summary(models: dict, group: str) -> dict:
    """Counts of the models of one group that meet each target."""
    sel = {k: v for k, v in models.items() if v["group"] == group}
    if not sel:
        return {}
    ratios = [v["smooth_vs_poisson"] for v in sel.values() if _finite(v["smooth_vs_poisson"])]
    sheets = [v for v in sel.values() if v["sheet"]]
    return {
        "models": len(sel),
        "filled": sum(v["filled"] for v in sel.values()),
        "border_kept": (sum(v["border_kept"] for v in sheets), len(sheets)),
        "smooth_at_most_poisson": (sum(r <= 1.0 for r in ratios), len(ratios)),
        "smooth_share_ok": bool(ratios) and sum(r <= 1.0 for r in ratios) >= SMOOTH_SHARE * len(ratios),
        "smooth_worst": max(ratios) if ratios else math.nan,
        "detail_ok": sum(v["detail_ok"] for v in sel.values()),
        "relief_models": sum(v["relief"] for v in sel.values()),
        "detail_ok_relief": sum(v["detail_ok"] for v in sel.values() if v["relief"]),
        "detail_ok_plain": sum(v["detail_ok"] for v in sel.values() if not v["relief"]),
        "phantom": sum(v["phantom"] for v in sel.values()),
        "holds_shape": (sum(v["holds_shape"] for v in sel.values()),
                        sum(_finite(v["deep_ratio_smooth"]) for v in sel.values())),
        "dense_patches": (sum(v["dense_patches"] for v in sel.values()), sum(v["patches"] for v in sel.values())),
    }
