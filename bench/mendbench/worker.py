"""Runs one method in a fresh (spawned) Python process and reports its wall time and memory.

Peak memory is the child's ru_maxrss (RUSAGE_SELF, peak resident set) after the call; the
baseline is the same figure just before the call (interpreter, numpy, the method's imports and
the input arrays), so ``peak_rss_mb - baseline_rss_mb`` is what the completion itself needed."""

from __future__ import annotations

import multiprocessing as mp
import resource
import time
import traceback


def _child(conn, name, positions, normals, oracle):
    try:
        from mendbench import methods  # noqa: PLC0415

        if methods.METHODS[name][1] == "mend":
            methods._import_mend()
        elif methods.METHODS[name][1] == "poisson":
            import open3d  # noqa: F401,PLC0415
        base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        t = time.perf_counter()
        out, nrm, filled, timings, stats = methods.run(name, positions, normals, oracle)
        wall = time.perf_counter() - t
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        conn.send({"status": "ok", "positions": out, "normals": nrm, "filled": filled,
                   "timings": timings, "stats": stats, "wall_s": wall, "peak_rss_mb": peak,
                   "baseline_rss_mb": base})
    except Exception as exc:  # noqa: BLE001
        from mendbench import methods  # noqa: PLC0415

        status = "not available" if isinstance(exc, methods.NotAvailable) else "error"
        conn.send({"status": status, "message": f"{type(exc).__name__}: {exc}",
                   "traceback": traceback.format_exc()})
    finally:
        conn.close()


def run_isolated(name, positions, normals, oracle=None, timeout=900.0) -> dict:
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe(duplex=False)
    p = ctx.Process(target=_child, args=(child, name, positions, normals, oracle), daemon=True)
    p.start()
    child.close()
    result = None
    if parent.poll(timeout):
        try:
            result = parent.recv()
        except EOFError:
            result = None
    p.join(5.0)
    if p.is_alive():
        p.kill()
        p.join()
        return {"status": "error", "message": f"timed out after {timeout:.0f} s"}
    if result is None:
        return {"status": "error", "message": f"child died (exit code {p.exitcode})"}
    return result


def run_inline(name, positions, normals, oracle=None) -> dict:
    """In this process (for the trivial reference method): no memory figure."""
    from mendbench import methods  # noqa: PLC0415

    t = time.perf_counter()
    out, nrm, filled, timings, stats = methods.run(name, positions, normals, oracle)
    return {"status": "ok", "positions": out, "normals": nrm, "filled": filled,
            "timings": timings, "stats": stats, "wall_s": time.perf_counter() - t, "peak_rss_mb": None,
            "baseline_rss_mb": None}
