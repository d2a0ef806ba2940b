"""The completion benchmark on meshes: the cloud benchmark's cuts (same models, radii, seeds)
made as faces (:mod:`meshcut`), filled by Mend smooth, Mend with detail and a flat fill, each
scored with the cloud benchmark's point scores (:func:`metrics.score`) and the mesh scores of
:mod:`meshmetrics`. Cases run on worker processes as :mod:`runner`'s do."""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from . import flatfill, mesh, meshcut, meshmethods, meshmetrics, metrics, render, runner

#: issue #25's targets for every cut hole of every case (angles in degrees)
MIN_ANGLE, MEDIAN_ANGLE = 10.0, 40.0


def meets_targets(ms: dict, holes: int) -> bool:
    """Every cut hole closed, no non-manifold edge added to the input's own, no patch face
    crossing the mesh, the patch triangles' smallest angle >= MIN_ANGLE and the median of their
    smallest angles >= MEDIAN_ANGLE."""
    added = ms["non_manifold_edges"] - ms.get("non_manifold_edges_input", 0)
    return (ms["holes_closed"] == holes and ms["open_edges_in_cut_holes"] == 0 and added == 0
            and ms["crossing_faces"] == 0 and ms["min_angle"] >= MIN_ANGLE and ms["median_angle"] >= MEDIAN_ANGLE)


def _run_method(name, mc, server, timeout):
    """(status row, output vertices, new faces, face_hole, point-score output, filled mask)."""
    label, kind, options = meshmethods.METHODS[name]
    pos, faces = mc.positions, mc.faces
    if kind == "flat":
        t = time.perf_counter()
        res = meshmethods.flat(pos, mc.hole_loops)
        wall = time.perf_counter() - t
        row = {"status": "ok", "wall_s": wall, "stats": {"loops": res["loops_stats"]}}
        return row, res["positions"], res["faces"], res["face_hole"]
    call = (server.call("mendbench.meshmethods:mend_fill", (pos, faces, options), timeout) if server is not None
            else {"status": "ok", "result": meshmethods.mend_fill(pos, faces, options), "wall_s": float("nan"),
                  "peak_rss_mb": None})
    if call["status"] != "ok":
        return {"status": call["status"], "message": call.get("message", "")}, None, None, None
    res = call["result"]
    owner = meshmethods.loop_owners(res["loops"], mc.hole_loops, mc.hole_vertices(len(mc.hole_loops)))
    fh = meshmethods.face_holes(res["faces"], res["hole_id"], owner)
    row = {"status": "ok", "wall_s": call["wall_s"], "peak_rss_mb": call.get("peak_rss_mb"),
           "timings": res["timings"], "warnings": res["warnings"],
           "stats": {"loops": [{"id": lp["id"], "kind": lp["kind"], "points": int(len(lp["points"])),
                                "cut_hole": owner[lp["id"]], "filled": lp["id"] in res["filled_loops"]}
                               for lp in res["loops"]],
                     "stitched": [{k: v for k, v in s.items() if isinstance(v, (int, float, str, bool))}
                                  for s in res["stitched"]]}}
    return row, res["positions"], res["faces"], fh


def _points_of_fill(mc, out_v, new_faces, face_hole, spacing, seed):
    """The output cloud the point scores take, and its filled mask: the new vertices (Mend), or
    for a fill without new vertices (flat) points sampled on its cut-hole triangles at the
    spacing S (flatfill.sample_triangles)."""
    n = len(mc.positions)
    if len(out_v) > n:
        filled = np.zeros(len(out_v), np.uint8)
        filled[n:] = 1
        return np.asarray(out_v), filled
    pts = flatfill.sample_triangles(out_v, new_faces[face_hole >= 0], spacing, seed).astype(np.float32)
    out = np.concatenate([mc.positions, pts])
    filled = np.concatenate([np.zeros(n, np.uint8), np.ones(len(pts), np.uint8)])
    return out, filled


def run_case(task: dict, server=None) -> dict:
    """Cuts one case as faces, runs, scores and pictures every method; returns the case."""
    name, r, count, seed = task["model"], task["radius"], task["holes"], task["seed"]
    m, truth, graph = runner._model(name)
    mc = meshcut.make_mesh_cut(m, r, count, seed, graph)
    s = truth.spacing
    case = {"model": name, "group": mesh.MODELS[name].group, "sheet": mesh.MODELS[name].sheet,
            "radius": r, "holes": count, "seed": seed, "centres": mc.cut.seeds.tolist(),
            "vertices": len(m.vertices), "input_vertices": len(mc.positions), "input_faces": len(mc.faces),
            "removed": len(mc.cut.removed), "orphans": mc.orphans,
            "cut_loops_per_hole": [len(ls) for ls in mc.hole_loops], "own_loops": len(mc.own_loops),
            "cut_edges": int(len(mc.cut_edge_keys)), "spacing": s, "methods": []}
    tiles = []
    for name_m in task["methods"]:
        label = meshmethods.METHODS[name_m][0]
        row, out_v, new_f, fh = _run_method(name_m, mc, server, task["timeout"])
        row.update(method=name_m, label=label)
        if row["status"] != "ok":
            case["methods"].append(row)
            continue
        t = time.perf_counter()
        ms = meshmetrics.mesh_scores(mc.positions, mc.faces, out_v, new_f, fh, mc.cut_edge_keys, mc.cut_edge_hole,
                                     count)
        ms["targets_met"] = meets_targets(ms, count)
        pts, filled = _points_of_fill(mc, out_v, new_f, fh, s, seed)
        sc = metrics.score(mc.cut, pts, filled, truth)
        sc.pop("_errors"), sc.pop("_added")
        row.update(mesh=ms, scores=sc, scoring_s=time.perf_counter() - t)
        case["methods"].append(row)
        tiles.append((label, out_v, new_f, fh))
    if task["pictures"]:
        pic = Path(task["out_dir"]) / f"{name}_r{r:g}_h{count}_s{seed}.png"
        render_case(mc, tiles, pic)
        case["picture"] = pic.name
    return case


def _near(vertices, faces, view, reach):
    """The faces with a corner within ``reach`` of the view's centre (what a tile can show)."""
    if len(faces) == 0:
        return np.zeros(0, bool)
    d = np.linalg.norm(np.asarray(vertices, float)[faces] - view["centre"], axis=2).min(axis=1)
    return d < reach


def render_case(mc, fills, path: Path, size=(260, 200)):
    """One row per cut hole (at most 3): the holed input | the complete mesh (the removed faces
    in orange) | each fill (its new faces in orange, their edges drawn). fills: [(label,
    output vertices, new faces, face_hole)]."""
    m = mc.cut.mesh
    removed = np.zeros(len(m.vertices), bool)
    removed[mc.cut.removed] = True
    truth_col = np.where(removed[m.faces].any(axis=1)[:, None], render.ORANGE, render.GREY)
    rows = []
    for view in runner._hole_views(mc.cut)[:3]:
        reach = 3.0 * view["half_width"]
        row = []
        sel = _near(mc.positions, mc.faces, view, reach)
        row.append(render.labelled(render.rasterise(mc.positions, mc.faces[sel], np.tile(render.GREY, (sel.sum(), 1)),
                                                    view, size), "holed input"))
        sel = _near(m.vertices, m.faces, view, reach)
        row.append(render.labelled(render.rasterise(m.vertices, m.faces[sel], truth_col[sel], view, size), "truth"))
        for label, out_v, new_f, _ in fills:
            faces = np.concatenate([mc.faces, new_f])
            col = np.concatenate([np.tile(render.GREY, (len(mc.faces), 1)), np.tile(render.ORANGE, (len(new_f), 1))])
            edges = np.concatenate([np.zeros(len(mc.faces), bool), np.ones(len(new_f), bool)])
            sel = _near(out_v, faces, view, reach)
            row.append(render.labelled(render.rasterise(out_v, faces[sel], col[sel], view, size, edges=edges[sel]),
                                       label))
        rows.append(row)
    render.write_png(path, render.sheet(rows))


# ---------------------------------------------------------------------------- the run
def plan(models, radii, hole_counts, seeds, method_names, out_dir, pictures=True, timeout=900.0) -> list[dict]:
    """Every case, seed by seed (a run stopped early has whole seeds done, see partial.json)."""
    return [{"kind": "mesh-case", "model": m, "radius": float(r), "holes": int(c), "seed": int(s),
             "methods": list(method_names), "out_dir": str(out_dir), "pictures": bool(pictures),
             "timeout": float(timeout)}
            for s in seeds for m in models for r in radii for c in hole_counts]


def run(models, radii, hole_counts, seeds, method_names, out_dir: Path, jobs=None, pictures=True, timeout=900.0,
        log=print) -> dict:
    """Runs every case on ``jobs`` worker processes (default: one per CPU), writes results.json
    in ``out_dir`` (and partial.json, the cases done so far, after each) and returns the
    result."""
    t_run = time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    tasks = plan(models, radii, hole_counts, seeds, method_names, out_dir, pictures, timeout)
    cases = []

    def done_one(msg, done):
        task = msg["task"]
        cases.append(msg["result"])
        (out_dir / "partial.json").write_text(json.dumps({"cases": cases}, default=runner._json_default))
        brief = " ".join(
            f"{row['method']}={row['mesh']['holes_closed']}/{task['holes']} closed, "
            f"{row['mesh']['crossing_faces']} crossing, min {row['mesh']['min_angle']:.1f}, "
            f"median {row['mesh']['median_angle']:.1f};"
            for row in msg["result"]["methods"] if row.get("status") == "ok")
        log(f"[{done}/{len(tasks)}] {runner.task_label(task)} ({msg['seconds']:.1f} s) {brief}")

    errors, jobs = runner.run_tasks(tasks, jobs, done_one, log)
    cases.sort(key=lambda c: (mesh.names().index(c["model"]), c["radius"], c["holes"], c["seed"]))
    result = {
        "date": _dt.datetime.now().isoformat(timespec="seconds"), "commit": runner._git_commit(),
        "host": {"cpus": os.cpu_count(), "jobs": jobs, "machine": platform.machine(),
                 "python": platform.python_version(), "numpy": np.__version__},
        "parameters": {"models": list(models), "radii": list(radii), "holes": list(hole_counts),
                       "seeds": list(seeds), "methods": list(method_names)},
        "groups": {m: mesh.MODELS[m].group for m in models},
        "cases": cases, "errors": errors, "wall_s": time.perf_counter() - t_run,
    }
    (out_dir / "results.json").write_text(json.dumps(result, indent=1, default=runner._json_default))
    return result
