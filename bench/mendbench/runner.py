"""Runs the benchmark: models x radii x hole counts x seeds, in parallel over cases, and writes
results.json (every score of every method of every case) and the pictures.

Each worker process takes cases from a queue; it keeps the models it has loaded, cuts the holes,
runs the methods (the oracles in itself, the others in its own method child, see
:mod:`worker`), scores them and sends the case back. Cases are independent and every method is
deterministic, so the result does not depend on how the cases were spread over the workers."""

from __future__ import annotations

import datetime as _dt
import json
import multiprocessing as mp
import os
import platform
import queue
import subprocess
import time
import traceback
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from . import holes, mesh, methods, metrics, render, worker

_MODEL_CACHE: dict = {}


def _model(name: str):
    """(mesh, Truth, edge graph) of a model, kept for the worker's next cases."""
    if name not in _MODEL_CACHE:
        if len(_MODEL_CACHE) >= 3:
            _MODEL_CACHE.pop(next(iter(_MODEL_CACHE)))
        m = mesh.load(name)
        _MODEL_CACHE[name] = (m, metrics.Truth(m), holes.edge_graph(m.vertices, m.faces))
    return _MODEL_CACHE[name]


def _git_commit():
    try:
        return subprocess.run(["git", "-C", str(methods.REPO), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, timeout=10).stdout.strip()
    except Exception:  # noqa: BLE001
        return ""


# ---------------------------------------------------------------------------- loops
def mesh_border_loops(m: mesh.Mesh) -> list[np.ndarray]:
    """The mesh's own boundary loops (edges used by one triangle), as vertex index arrays."""
    from scipy.sparse import coo_matrix  # noqa: PLC0415
    from scipy.sparse.csgraph import connected_components  # noqa: PLC0415

    e = np.sort(np.concatenate([m.faces[:, [0, 1]], m.faces[:, [1, 2]], m.faces[:, [2, 0]]]), axis=1)
    uniq, counts = np.unique(e, axis=0, return_counts=True)
    b = uniq[counts == 1]
    if len(b) == 0:
        return []
    n = len(m.vertices)
    _, label = connected_components(coo_matrix((np.ones(len(b)), (b[:, 0], b[:, 1])), shape=(n, n)), directed=False)
    verts = np.unique(b)
    return [verts[label[verts] == lab] for lab in np.unique(label[verts])]


def match_loops(loops: list, loop_points: np.ndarray, targets: list[np.ndarray], radius: float) -> list:
    """For each detected loop, the target (a cut hole's rim or a model's own opening: arrays of
    points) that most of its points lie within ``radius`` of, or -1."""
    if not targets:
        return [-1] * len(loops)
    trees = [cKDTree(t) for t in targets]
    out = []
    for loop in loops:
        pts = loop_points[loop["points"]]
        near = [np.mean(tree.query(pts)[0] <= radius) for tree in trees]
        best = int(np.argmax(near))
        out.append(best if near[best] > 0.5 else -1)
    return out


def cut_rims(cut) -> list[np.ndarray]:
    """Per cut hole, the input rows on its rim: the vertices of the border edges that removing
    the hole's faces (every face with a removed vertex) leaves."""
    m = cut.mesh
    row = np.full(len(m.vertices), -1, dtype=np.int64)
    row[cut.keep] = np.arange(len(cut.keep))
    faces = np.asarray(m.faces)
    rims = []
    for h in range(len(cut.seeds)):
        removed = np.zeros(len(m.vertices), dtype=bool)
        removed[cut.removed[cut.hole_of_removed == h]] = True
        gone = removed[faces].any(axis=1)
        border = mesh.boundary_vertices(faces[~gone], len(m.vertices))
        beside = np.zeros(len(m.vertices), dtype=bool)
        beside[faces[gone].ravel()] = True
        rim = row[np.flatnonzero(border & beside & ~removed)]
        rims.append(rim[rim >= 0])
    return rims


def rim_coverage(cut, loops: list, spacing: float) -> list[float]:
    """Per cut hole, the fraction of its rim rows (cut_rims) within 2 s of a point of a loop
    detection calls a hole, s the larger of S and the input's mean density spacing
    (r_16 sqrt(pi / 16)) over the 8 rows around the rim row; NaN for a hole without rim rows."""
    inp = cut.input_positions.astype(np.float64)
    tree = cKDTree(inp)
    hole_points = [inp[lp["points"]] for lp in loops if lp["kind"] == "hole"]
    found = cKDTree(np.concatenate(hole_points)) if hole_points else None
    out = []
    for rim in cut_rims(cut):
        if len(rim) == 0:
            out.append(float("nan"))
        elif found is None:
            out.append(0.0)
        else:
            _, around = tree.query(inp[rim], k=min(8, len(inp)))
            around = around.reshape(len(rim), -1)
            kth, _ = tree.query(inp[around.ravel()], k=min(17, len(inp)))
            kth = kth.reshape(around.size, -1)[:, -1]
            density = (kth * np.sqrt(np.pi / 16.0)).reshape(around.shape).mean(axis=1)
            dist, _ = found.query(inp[rim])
            out.append(float(np.mean(dist <= 2.0 * np.maximum(spacing, density))))
    return out


def cut_hole_loops(cut, loops: list, filled_ids: list, spacing: float) -> list:
    """Per cut hole: the loops detection found around it (kind, reason, points) and whether the
    fill took them."""
    inp = cut.input_positions.astype(np.float64)
    rims = [cut.removed_positions[cut.hole_of_removed == h] for h in range(len(cut.seeds))]
    owner = match_loops(loops, inp, rims, 3.0 * spacing)
    per_hole = [{"hole": h, "loops": []} for h in range(len(cut.seeds))]
    for loop, h in zip(loops, owner):
        if h >= 0:
            per_hole[h]["loops"].append({"kind": loop["kind"], "reason": loop["reason"],
                                         "points": int(len(loop["points"])),
                                         "filled": loop["id"] in filled_ids})
    return per_hole


def openings_report(name: str) -> dict:
    """What Mend's detection does with the complete model's cloud: each of the model's own
    openings (its boundary loops) with the kind detection gives it and why, and the loops that
    are not an opening (gaps of the sampling)."""
    m, truth, _ = _model(name)
    pts = np.ascontiguousarray(m.vertices, dtype=np.float32)
    nrm = np.ascontiguousarray(m.normals, dtype=np.float32)
    mend = methods._import_mend()
    t = time.perf_counter()
    loops = methods.loops(mend, pts, nrm)
    seconds = time.perf_counter() - t
    borders = mesh_border_loops(m)
    owner = match_loops(loops, m.vertices, [m.vertices[b] for b in borders], 2.0 * truth.spacing)
    openings = []
    for i, b in enumerate(borders):
        found = [lp for lp, o in zip(loops, owner) if o == i]
        openings.append({"edges": int(len(b)), "perimeter": float(_perimeter(m.vertices[b])),
                         "found": [{"kind": lp["kind"], "reason": lp["reason"], "points": int(len(lp["points"]))}
                                   for lp in found]})
    others = [{"kind": lp["kind"], "reason": lp["reason"], "points": int(len(lp["points"])),
               "diameter": lp["diameter"]} for lp, o in zip(loops, owner) if o < 0]
    return {"model": name, "openings": openings, "other_loops": others, "detect_s": seconds}


def _perimeter(points: np.ndarray) -> float:
    """Length of a closed polyline through the points in nearest-neighbour order (a loop's
    vertices come unordered from the edge set; greedy order is exact for a simple loop)."""
    if len(points) < 2:
        return 0.0
    left = list(range(1, len(points)))
    order, total = [0], 0.0
    while left:
        d = np.linalg.norm(points[left] - points[order[-1]], axis=1)
        k = int(np.argmin(d))
        total += float(d[k])
        order.append(left.pop(k))
    return total + float(np.linalg.norm(points[order[-1]] - points[0]))


# ---------------------------------------------------------------------------- one case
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
            row.append(render.labelled(render.splat(np.concatenate([inp, ap]), np.concatenate([inn, an]), col, view,
                                                    size, rad), label))
        for label, ap, an, e in fills:
            if e is None:
                continue
            col = np.concatenate([grey_in, render.palette(e / emax)])
            row.append(render.labelled(render.splat(np.concatenate([inp, ap]), np.concatenate([inn, an]), col, view,
                                                    size, rad), "err " + label))
        rows.append(row)
    rows[-1] = rows[-1] + [render.colorbar(size[0], size[1], "0", f"{emax:.1e}")]
    render.write_png(path, render.sheet(rows))


PICTURED = {"mend-smooth", "mend-tr", "poisson"}


def _cache_key(name, positions, normals) -> str:
    """Digest of a method call that does not depend on this repository's code (Poisson): the
    method, its options, the peer library's version and the input arrays."""
    import hashlib  # noqa: PLC0415
    import importlib.metadata  # noqa: PLC0415

    try:
        version = importlib.metadata.version("open3d")
    except importlib.metadata.PackageNotFoundError:
        version = "?"
    h = hashlib.sha256(repr((name, methods.METHODS[name][2], version)).encode())
    h.update(np.ascontiguousarray(positions).tobytes())
    h.update(np.ascontiguousarray(normals).tobytes())
    return h.hexdigest()[:32]


def run_peer(server, name, inp, inn, timeout, cache_dir):
    """A peer's call (Poisson), from the cache when the same call ran before: its output depends
    on the input and the peer library only, not on Mend, and it is deterministic (one thread)."""
    path = None if cache_dir is None else Path(cache_dir) / f"{_cache_key(name, inp, inn)}.npz"
    if path is not None and path.exists():
        with np.load(path, allow_pickle=False) as z:
            return {"status": "ok", "positions": z["positions"], "normals": z["normals"], "filled": z["filled"],
                    "timings": {}, "stats": {}, "wall_s": float(z["wall_s"]), "peak_rss_mb": float(z["peak_rss_mb"]),
                    "baseline_rss_mb": float(z["baseline_rss_mb"]), "cached": True}
    res = server.run(name, inp, inn, None, timeout)
    if path is not None and res["status"] == "ok":
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, positions=res["positions"], normals=res["normals"], filled=res["filled"],
                 wall_s=res["wall_s"], peak_rss_mb=res["peak_rss_mb"] or np.nan,
                 baseline_rss_mb=res["baseline_rss_mb"] or np.nan)
        tmp.replace(path)
    return res


def run_case(task: dict, server: worker.MethodServer | None = None) -> dict:
    """Cuts one case, runs and scores every method on it; returns the case as a JSON-able dict."""
    name, r, count, seed = task["model"], task["radius"], task["holes"], task["seed"]
    m, truth, graph = _model(name)
    cut = holes.cut_holes(m, r, holes.choose_seeds(m, r, count, seed, graph), graph)
    inp, inn = cut.input_positions, cut.input_normals
    s = truth.spacing
    case = {"model": name, "group": mesh.MODELS[name].group, "sheet": mesh.MODELS[name].sheet,
            "radius": r, "holes": count, "seed": seed, "centres": cut.seeds.tolist(),
            "vertices": len(m.vertices), "input_points": len(inp), "removed": len(cut.removed),
            "removed_per_hole": np.bincount(cut.hole_of_removed, minlength=count).tolist(),
            "spacing": s, "methods": []}
    oracle = {"removed_positions": cut.removed_positions, "removed_normals": cut.removed_normals}
    if "shuffled" in task["methods"]:
        oracle["shuffled_positions"] = metrics.shuffled_relief(m, cut, s, seed)
    fills = []
    for name_m in task["methods"]:
        label, kind, _ = methods.METHODS[name_m]
        row = {"method": name_m, "label": label}
        if kind == "oracle" or server is None:
            res = worker.call(name_m, inp, inn, oracle)
        elif kind == "poisson":
            res = run_peer(server, name_m, inp, inn, task["timeout"], task.get("cache"))
        else:
            res = server.run(name_m, inp, inn, None, task["timeout"])
        if res["status"] != "ok":
            row.update(status=res["status"], message=res.get("message", ""))
            case["methods"].append(row)
            continue
        t = time.perf_counter()
        sc = metrics.score(cut, res["positions"], res["filled"], truth, whole_surface=kind == "poisson")
        errors, added = sc.pop("_errors"), sc.pop("_added")
        stats = dict(res.get("stats") or {})
        loops = stats.pop("loops", None)
        if loops is not None:
            case["detection"] = {"loops": len(loops), "kinds": {k: sum(lp["kind"] == k for lp in loops)
                                                                  for k in ("hole", "border")},
                                 "cut_holes": cut_hole_loops(cut, loops, stats.get("filled", []), s)}
        row.update(status="ok", scores=sc, wall_s=res["wall_s"], timings=res["timings"], stats=stats,
                   cached=bool(res.get("cached")),
                   peak_rss_mb=res["peak_rss_mb"], baseline_rss_mb=res["baseline_rss_mb"],
                   scoring_s=time.perf_counter() - t)
        case["methods"].append(row)
        if task["pictures"] and name_m in PICTURED:
            out_pos = np.asarray(res["positions"])
            fmask = np.asarray(res["filled"]).astype(bool)
            if len(fmask) == len(out_pos):
                add = out_pos[fmask].astype(float)
                keep = metrics.in_cut_holes(add, truth.tree, np.isin(np.arange(len(m.vertices)), cut.removed))
                added_n = np.asarray(res["normals"])[fmask][keep]
                if len(added_n) == len(added):
                    fills.append((label.replace("Open3D ", ""), added, added_n, errors))
    if task["pictures"]:
        pic = Path(task["out_dir"]) / f"{name}_r{r:g}_h{count}_s{seed}.png"
        render_case(cut, s, fills, pic)
        case["picture"] = pic.name
    return case


# ---------------------------------------------------------------------------- parallel run
def _work(tasks: mp.Queue, results: mp.Queue):
    server = worker.MethodServer()
    try:
        while True:
            task = tasks.get()
            if task is None:
                return
            t = time.perf_counter()
            try:
                if task["kind"] == "openings":
                    out = openings_report(task["model"])
                elif task["kind"] == "mesh-case":  # the mesh benchmark's (bench/mesh_completion.py)
                    from .meshrunner import run_case as run_mesh_case  # noqa: PLC0415

                    out = run_mesh_case(task, server)
                else:
                    out = run_case(task, server)
                results.put({"task": task, "ok": True, "result": out, "seconds": time.perf_counter() - t})
            except Exception as exc:  # noqa: BLE001
                results.put({"task": task, "ok": False, "error": f"{type(exc).__name__}: {exc}",
                             "traceback": traceback.format_exc(), "seconds": time.perf_counter() - t})
    finally:
        server.close()


def plan(models, radii, hole_counts, seeds, method_names, out_dir, pictures=True, timeout=900.0,
         cache=None) -> list[dict]:
    """Every task of a run: one per case, and one openings report per model."""
    tasks = [{"kind": "openings", "model": m} for m in models]
    for m in models:
        for r in radii:
            for count in hole_counts:
                for seed in seeds:
                    tasks.append({"kind": "case", "model": m, "radius": float(r), "holes": int(count),
                                  "seed": int(seed), "methods": list(method_names), "out_dir": str(out_dir),
                                  "pictures": bool(pictures), "timeout": float(timeout),
                                  "cache": None if cache is None else str(cache)})
    return tasks


def add_case_arguments(ap, method_names: list, default_methods: list, models_help: str = "default: every model"):
    """The command-line flags the cloud and the mesh benchmarks share: which cases and methods,
    the workers, the run folder, pictures and the time limit per method call."""
    ap.add_argument("--models", nargs="+", choices=list(mesh.MODELS), help=models_help)
    ap.add_argument("--group", nargs="+", choices=mesh.GROUPS, help="only the models of these groups")
    ap.add_argument("--radii", nargs="+", type=float, default=[0.05, 0.1])
    ap.add_argument("--holes", nargs="+", type=int, default=[1, 3])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3], help="seeds of the hole centres")
    ap.add_argument("--quick", action="store_true", help="the quick subset: seed 1, r = 0.1, one hole")
    ap.add_argument("--methods", nargs="+", default=default_methods, choices=list(method_names))
    ap.add_argument("--jobs", type=int, default=None, help="worker processes (default: one per CPU)")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[2] / "out" / "bench"))
    ap.add_argument("--no-pictures", action="store_true")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per method call")


def task_label(task: dict) -> str:
    """A task as the run's log names it: the model, and the case's radius, holes and seed."""
    if task["kind"] == "openings":
        return task["model"]
    return f"{task['model']} r={task['radius']:g} holes={task['holes']} seed={task['seed']}"


def run_tasks(tasks: list[dict], jobs, on_done, log=print) -> tuple[list, int]:
    """Runs ``tasks`` on ``jobs`` spawned worker processes (default: one per CPU; see _work).
    Each finished task's message goes to ``on_done(message, tasks done so far)``; a failed one
    is logged and kept among the errors instead. Returns (errors, the number of workers)."""
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(tasks)))
    ctx = mp.get_context("spawn")
    task_q, result_q = ctx.Queue(), ctx.Queue()
    for task in tasks:
        task_q.put(task)
    procs = [ctx.Process(target=_work, args=(task_q, result_q)) for _ in range(jobs)]
    for p in procs:
        task_q.put(None)
        p.start()
    errors = []
    for done in range(1, len(tasks) + 1):
        while True:
            try:
                msg = result_q.get(timeout=30.0)
                break
            except queue.Empty:
                if not any(p.is_alive() for p in procs):
                    raise RuntimeError(f"every worker died; {len(tasks) - done + 1} tasks not run")
        if not msg["ok"]:
            errors.append({"task": msg["task"], "error": msg["error"], "traceback": msg["traceback"]})
            log(f"[{done}/{len(tasks)}] {task_label(msg['task'])}: FAILED {msg['error']}")
            continue
        on_done(msg, done)
    for p in procs:
        p.join()
    return errors, jobs


def _case_order(case):
    return (mesh.names().index(case["model"]), case["radius"], case["holes"], case["seed"])


def run(models, radii, hole_counts, seeds, method_names, out_dir: Path, jobs=None, pictures=True,
        timeout=900.0, log=print, cache=None) -> dict:
    """Runs every case on ``jobs`` worker processes (default: one per CPU) and writes
    results.json in ``out_dir``. ``cache``: a folder for the peers' outputs (see run_peer), or
    None. Returns the result."""
    t_run = time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    avail = {m: methods.availability(m) for m in method_names}
    for m, (ok, why) in avail.items():
        log(f"  method {m}: {'available' if ok else 'NOT AVAILABLE: ' + why}")
    usable = [m for m in method_names if avail[m][0]]
    tasks = plan(models, radii, hole_counts, seeds, usable, out_dir, pictures, timeout, cache)
    cases, openings = [], []

    def done_one(msg, done):
        task = msg["task"]
        if task["kind"] == "openings":
            openings.append(msg["result"])
            return
        cases.append(msg["result"])
        rows = {r["method"]: r for r in msg["result"]["methods"]}
        brief = " ".join(f"{k}={rows[k]['scores']['coverage']:.2f}/{rows[k]['scores']['mean_error']:.1e}"
                         for k in ("mend-smooth", "mend-tr", "poisson") if rows.get(k, {}).get("status") == "ok")
        log(f"[{done}/{len(tasks)}] {task_label(task)} ({msg['seconds']:.1f} s) coverage/mean error: {brief}")

    errors, jobs = run_tasks(tasks, jobs, done_one, log)
    cases.sort(key=_case_order)
    openings.sort(key=lambda o: mesh.names().index(o["model"]))
    result = {
        "date": _dt.datetime.now().isoformat(timespec="seconds"), "commit": _git_commit(),
        "host": {"cpus": os.cpu_count(), "jobs": jobs, "machine": platform.machine(),
                 "python": platform.python_version(), "numpy": np.__version__},
        "parameters": {"models": list(models), "radii": list(radii), "holes": list(hole_counts),
                       "seeds": list(seeds), "methods": list(method_names)},
        "availability": {m: {"available": ok, "reason": why} for m, (ok, why) in avail.items()},
        "groups": {m: mesh.MODELS[m].group for m in models},
        "cases": cases, "openings": openings, "errors": errors,
        "wall_s": time.perf_counter() - t_run,
    }
    (out_dir / "results.json").write_text(json.dumps(result, indent=1, default=_json_default))
    return result


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))
