"""The detail synthesis issue's targets, judged per model: "detail ratio 0.8-1.25 on every
model; mean error no worse than smooth and than Poisson".

A model's detail ratio is the geometric mean of a method's ratios over that model's cases (and
over every run given, so over seeds); its mean error is the arithmetic mean of the cases' mean
errors, compared with smooth's and Poisson's over the same cases. Only cases where the method,
smooth and Poisson all added points count, so that no method is compared on cases another
skipped. By point is the issue's measure; by area is shown beside it (see the README's
protocol: Poisson's vertices crowd the rim, where every method is accurate)."""

from __future__ import annotations

import math

SMOOTH, POISSON = "mend-smooth", "poisson"
DETAIL_RANGE = (0.8, 1.25)


def in_detail_range(ratio: float) -> bool:
    return DETAIL_RANGE[0] <= ratio <= DETAIL_RANGE[1]


def _finite(value) -> bool:
    return value is not None and math.isfinite(value)


def per_model(results: list[dict]) -> dict:
    """{(method label, model): {"runs": n, "detail": geometric mean, "point": (err, smooth's,
    Poisson's), "area": (same by area)}} for every method other than truth, smooth and Poisson,
    pooled over the runs' cases of each model."""
    pooled = {}
    for result in results:
        for case in result["cases"]:
            rows = {r["method"]: r for r in case["methods"] if r.get("status") == "ok"}
            smooth, poisson = rows.get(SMOOTH), rows.get(POISSON)
            if smooth is None or poisson is None:
                continue
            for name, row in rows.items():
                if name in ("truth", SMOOTH, POISSON):
                    continue
                trio = [row["scores"], smooth["scores"], poisson["scores"]]
                errors_known = all(_finite(s.get(f)) for s in trio for f in ("mean_error", "mean_error_area"))
                if not errors_known or not row["scores"].get("detail_ratio", 0) > 0:
                    continue
                entry = pooled.setdefault((row["label"], case["model"]),
                                          {"runs": 0, "logs": [], "point": [0.0, 0.0, 0.0], "area": [0.0, 0.0, 0.0]})
                entry["runs"] += 1
                entry["logs"].append(math.log(row["scores"]["detail_ratio"]))
                for i, s in enumerate(trio):
                    entry["point"][i] += s["mean_error"]
                    entry["area"][i] += s["mean_error_area"]
    out = {}
    for key, e in pooled.items():
        n = e["runs"]
        out[key] = {"runs": n, "detail": math.exp(sum(e["logs"]) / n),
                    "point": tuple(v / n for v in e["point"]), "area": tuple(v / n for v in e["area"])}
    return out


def met(entry: dict, measure: str = "point") -> bool:
    """All three targets on one model: detail in range, error no worse than smooth's and than
    Poisson's (by point, the issue's measure, or by area)."""
    err, smooth, poisson = entry[measure]
    return in_detail_range(entry["detail"]) and err <= smooth and err <= poisson


def table(results: list[dict]) -> str:
    """Markdown: one row per method and model; empty when no run has smooth and Poisson."""
    models = per_model(results)
    if not models:
        return ""
    lines = ["| method | model | cases | detail (geometric mean) | mean err / smooth's (by point, by area) | "
             "mean err / Poisson's (by point, by area) | targets met (by point, by area) |",
             "|---|---|---|---|---|---|---|"]
    for (label, model), e in models.items():
        (p, ps, pp), (a, as_, ap) = e["point"], e["area"]
        verdict = ", ".join("yes" if met(e, measure) else "no" for measure in ("point", "area"))
        lines.append(f"| {label} | {model} | {e['runs']} | {e['detail']:.2f} | {p / ps:.2f}x, {a / as_:.2f}x | "
                     f"{p / pp:.2f}x, {a / ap:.2f}x | {verdict} |")
    return "\n".join(lines) + "\n"
