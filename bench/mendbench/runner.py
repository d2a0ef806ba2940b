"""Runs the benchmark: models x radii x hole counts x methods, writes results.json,
results.md and the pictures of every case."""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import subprocess
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from . import holes, mesh, methods, metrics, render, worker

COLUMNS = ["model", "r", "holes", "method", "max err", "mean err", "mean err (area)", "max (1e-4)", "avg (1e-5)",
           "coverage", "density", "outside", "detail", "lost/moved", "time (s)", "peak MB"]


STAGE_NOTE = ("Time per stage of the detail fills, in seconds (* = summed over holes, which run in "
              "parallel, so a sum can exceed the stage's wall time), and the texture optimization's "
              "iterations per hole filled with detail (the fine pass; it stops when the matches stop "
              "changing or at its cap). Those holes include the scan's own gaps that Mend finds and "
              "fills (the bunny's base), so there can be more of them than holes cut:")


def _fmt(x, spec):
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "-"
    return format(x, spec)


def row_cells(case, row):
    base = [case["model"], f'{case["radius"]:g}', str(case["holes"]), row["label"]]
    if row["status"] != "ok":
        return base + [row["status"]] + [""] * (len(COLUMNS) - len(base) - 1)
    s = row["scores"]
    return base + [
        _fmt(s["max_error"], ".2e"), _fmt(s["mean_error"], ".2e"), _fmt(s.get("mean_error_area"), ".2e"),
        _fmt(s["max_error"] * 1e4, ".1f"), _fmt(s["mean_error"] * 1e5, ".2f"),
        _fmt(s["coverage"], ".3f"), _fmt(s["density_ratio"], ".2f"),
        # Poisson returns a whole surface: its points outside the holes are not "extra"
        "-" if methods.METHODS[row["method"]][1] == "poisson"
        else str(s["added_outside_cut_holes"] + s["added_non_finite"]), _fmt(s["detail_ratio"], ".2f"),
        f'{s["lost"]}/{s["moved"]}', _fmt(row["wall_s"], ".2f"), _fmt(row["peak_rss_mb"], ".0f"),
    ]


def markdown_table(result: dict) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for case in result["cases"]:
        for row in case["methods"]:
            lines.append("| " + " | ".join(row_cells(case, row)) + " |")
    return "\n".join(lines) + "\n"


_SUMMED = " (sum over holes)"


def _iterations_cell(stats: dict) -> str:
    its = (stats or {}).get("iterations")
    if not its:
        return "-"
    return f"{min(its)}-{max(its)} (mean {sum(its) / len(its):.1f})" if len(its) > 1 else str(its[0])


def stage_table(result: dict, kinds=("mend",)) -> str:
    """Seconds per stage of the detail methods (the stages Mend reports, in its order; * =
    summed over holes, which run in parallel) and the texture optimization's iterations per
    hole; empty when no row has stage times."""
    rows = [(case, row) for case in result["cases"] for row in case["methods"]
            if row.get("status") == "ok" and methods.METHODS.get(row["method"], ("", ""))[1] in kinds
            and row.get("timings") and (row.get("stats") or {}).get("iterations") is not None
            and "detail synthesis" in row["timings"]]
    if not rows:
        return ""
    stages = []
    for _, row in rows:
        for key in row["timings"]:
            if key not in stages:
                stages.append(key)
    names = [k.replace(_SUMMED, "*") for k in stages]
    header = ["model", "r", "holes", "method", *names, "total (s)", "iterations per hole"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for case, row in rows:
        cells = [case["model"], f'{case["radius"]:g}', str(case["holes"]), row["label"]]
        cells += [_fmt(row["timings"].get(k), ".2f") for k in stages]
        cells += [_fmt(row["wall_s"], ".2f"), _iterations_cell(row.get("stats"))]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _git_commit():
    try:
        return subprocess.run(["git", "-C", str(methods.REPO), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, timeout=10).stdout.strip()
    except Exception:  # noqa: BLE001
        return ""


def _hole_views(cut):
    views = []
    for h in range(len(cut.seeds)):
        sel = cut.removed[cut.hole_of_removed == h]
        centre = cut.mesh.vertices[sel].mean(axis=0)
        nrm = cut.mesh.normals[sel].mean(axis=0)
        if np.linalg.norm(nrm) < 1e-9:
            nrm = cut.mesh.normals[cut.seeds[h]]
        views.append(render.view_of(centre, nrm / np.linalg.norm(nrm), 2.0 * cut.radius))
    return views


def render_case(cut, spacing, fills, path: Path, size=(240, 180)):
    """fills: [(label, added positions, added normals, errors or None)]. One row per hole
    (at most 3): holed input | truth | each fill | each error map; a colour bar at the end."""
    inp, inn = cut.input_positions, cut.input_normals
    mv, mn = cut.mesh.vertices, cut.mesh.normals
    grey_in = np.tile(render.GREY, (len(inp), 1))
    truth_col = np.tile(render.GREY, (len(mv), 1))
    truth_col[cut.removed] = render.ORANGE
    errs = [e for *_, e in fills if e is not None and len(e)]
    emax = max([float(np.max(e)) for e in errs], default=0.0) or 1e-6
    rows = []
    for view in _hole_views(cut)[:3]:
        px = size[0] / (2 * view["half_width"])
        rad = max(1.0, 1.0 * spacing * px)
        row = [render.labelled(render.splat(inp, inn, grey_in, view, size, rad), "holed input"),
               render.labelled(render.splat(mv, mn, truth_col, view, size, rad), "truth")]
        for label, ap, an, _ in fills:
            col = np.concatenate([grey_in, np.tile(render.ORANGE, (len(ap), 1))])
            row.append(render.labelled(render.splat(np.concatenate([inp, ap]),
                                                    np.concatenate([inn, an]), col, view, size,
                                                    rad), label))
        for label, ap, an, e in fills:
            if e is None:
                continue
            col = np.concatenate([grey_in, render.palette(e / emax)])
            row.append(render.labelled(render.splat(np.concatenate([inp, ap]),
                                                    np.concatenate([inn, an]), col, view, size,
                                                    rad), "err " + label))
        rows.append(row)
    rows[-1] = rows[-1] + [render.colorbar(size[0], size[1], "0", f"{emax:.1e}")]
    render.write_png(path, render.sheet(rows))


def run(models, radii, hole_counts, method_names, out_dir: Path, seed=1, pictures=True,
        timeout=900.0, log=print) -> dict:
    t_run = time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    avail = {m: methods.availability(m) for m in method_names}
    for m, (ok, why) in avail.items():
        log(f"  method {m}: {'available' if ok else 'NOT AVAILABLE: ' + why}")
    result = {
        "date": _dt.datetime.now().isoformat(timespec="seconds"), "commit": _git_commit(),
        "host": {"cpus": os.cpu_count(), "machine": platform.machine(),
                 "python": platform.python_version(), "numpy": np.__version__},
        "parameters": {"models": models, "radii": radii, "holes": hole_counts,
                       "methods": method_names, "seed": seed, "coverage_spacings": 2.0,
                       "detail_window_spacings": 5.0, "detail_margin_spacings": 2.0},
        "availability": {m: {"available": ok, "reason": why} for m, (ok, why) in avail.items()},
        "cases": [],
    }
    for model in models:
        t = time.perf_counter()
        m = mesh.load(model)
        graph = holes.edge_graph(m.vertices, m.faces)
        dist = metrics.TriangleDistance(m.vertices, m.faces)
        truth_tree = cKDTree(m.vertices)
        log(f"{model}: {len(m.vertices)} vertices, {len(m.faces)} triangles "
            f"({time.perf_counter() - t:.1f} s)")
        for r in radii:
            for count in hole_counts:
                cut = holes.cut_holes(m, r, holes.choose_seeds(m, r, count, seed, graph), graph)
                inp, inn = cut.input_positions, cut.input_normals
                spacing = metrics.mean_spacing(inp.astype(np.float64))
                case = {"model": model, "radius": r, "holes": count, "seeds": cut.seeds.tolist(),
                        "vertices": len(m.vertices), "input_points": len(inp),
                        "removed": len(cut.removed), "spacing": spacing, "methods": []}
                oracle = {"removed_positions": cut.removed_positions,
                          "removed_normals": cut.removed_normals}
                fills = []
                for name in method_names:
                    label = methods.METHODS[name][0]
                    row = {"method": name, "label": label}
                    if not avail[name][0]:
                        row.update(status="not available", message=avail[name][1])
                        case["methods"].append(row)
                        continue
                    if methods.METHODS[name][1] == "oracle":  # trivial: no process needed
                        res = worker.run_inline(name, inp, inn, oracle)
                    else:
                        res = worker.run_isolated(name, inp, inn, None, timeout)
                    if res["status"] != "ok":
                        row.update(status=res["status"], message=res.get("message", ""))
                        log(f"    {name}: {res['status']}: {res.get('message', '')}")
                        case["methods"].append(row)
                        continue
                    t = time.perf_counter()
                    s = metrics.score(cut, res["positions"], res["filled"], spacing, dist,
                                      truth_tree)
                    errors, added = s.pop("_errors"), s.pop("_added")
                    out_pos = np.asarray(res["positions"])
                    fmask = np.asarray(res["filled"]).astype(bool)
                    added_n = np.asarray(res["normals"])[fmask] if len(fmask) == len(out_pos) else None
                    if added_n is not None:
                        keep = metrics.in_cut_holes(out_pos[fmask].astype(float), truth_tree,
                                                    np.isin(np.arange(len(m.vertices)), cut.removed))
                        added_n = added_n[keep]
                    row.update(status="ok", scores=s, wall_s=res["wall_s"],
                               timings=res["timings"], stats=res.get("stats", {}),
                               peak_rss_mb=res["peak_rss_mb"],
                               baseline_rss_mb=res["baseline_rss_mb"],
                               scoring_s=time.perf_counter() - t)
                    case["methods"].append(row)
                    if name != "truth" and added_n is not None and len(added_n) == len(added):
                        fills.append((label.replace("Open3D ", ""), added, added_n, errors))
                    log(f"    {model} r={r:g} holes={count} {name}: max {s['max_error']:.2e} "
                        f"mean {s['mean_error']:.2e} cov {s['coverage']:.3f} "
                        f"dens {s['density_ratio']:.2f} detail {s['detail_ratio']:.2f} "
                        f"lost/moved {s['lost']}/{s['moved']} {res['wall_s']:.2f} s")
                if pictures:
                    pic = out_dir / f"{model}_r{r:g}_h{count}.png"
                    render_case(cut, spacing, fills, pic)
                    case["picture"] = pic.name
                result["cases"].append(case)
    result["wall_s"] = time.perf_counter() - t_run
    (out_dir / "results.json").write_text(json.dumps(result, indent=1, default=_json_default))
    stages = stage_table(result)
    (out_dir / "results.md").write_text(markdown_table(result) + ("\n" + STAGE_NOTE + "\n\n" + stages if stages else ""))
    return result


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))
