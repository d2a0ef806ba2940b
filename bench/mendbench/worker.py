"""Runs the methods in a child process of their own, one per benchmark worker, so that a crash,
a hang or a leak of one method cannot touch the others or the scores.

The child is started once (spawned: numpy, Mend and Open3D imported once) and serves calls
until it fails or times out, when the next call starts a new one. Peak memory is the child's
peak resident set during the call: the high-water mark is reset before it (Linux
``/proc/self/clear_refs``, 5) and read after it (``VmHWM``); the baseline is the resident set
just before the call, so ``peak_rss_mb - baseline_rss_mb`` is what the call itself needed."""

from __future__ import annotations

import multiprocessing as mp
import time
import traceback


def _rss_mb(field: str) -> float | None:
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(field + ":"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None


def _reset_peak() -> None:
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
    except OSError:
        pass


def call(name, positions, normals, oracle=None) -> dict:
    """One method call in this process, timed; Mend's detection (untimed) for the smooth method."""
    from mendbench import methods  # noqa: PLC0415

    try:
        kind = methods.METHODS[name][1]
        _reset_peak()
        base = _rss_mb("VmRSS")
        t = time.perf_counter()
        out, nrm, filled, timings, stats = methods.run(name, positions, normals, oracle)
        wall = time.perf_counter() - t
        peak = _rss_mb("VmHWM")
        if kind == "mend" and not methods.METHODS[name][2].get("detail", True):
            stats["loops"] = methods.loops(methods._import_mend(), positions, normals)
        return {"status": "ok", "positions": out, "normals": nrm, "filled": filled, "timings": timings,
                "stats": stats, "wall_s": wall, "peak_rss_mb": peak if kind != "oracle" else None,
                "baseline_rss_mb": base if kind != "oracle" else None}
    except Exception as exc:  # noqa: BLE001
        status = "not available" if isinstance(exc, methods.NotAvailable) else "error"
        return {"status": status, "message": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc()}


def call_target(target: str, args: tuple) -> dict:
    """One call of any function ``"module:function"`` of mendbench in this process, timed, with
    its peak memory as :func:`call` measures it; its result (any picklable value) under
    ``"result"``."""
    import importlib  # noqa: PLC0415

    from mendbench import methods  # noqa: PLC0415

    try:
        module, name = target.split(":")
        fn = getattr(importlib.import_module(module), name)
        _reset_peak()
        base = _rss_mb("VmRSS")
        t = time.perf_counter()
        result = fn(*args)
        wall = time.perf_counter() - t
        return {"status": "ok", "result": result, "wall_s": wall, "peak_rss_mb": _rss_mb("VmHWM"),
                "baseline_rss_mb": base}
    except Exception as exc:  # noqa: BLE001
        status = "not available" if isinstance(exc, methods.NotAvailable) else "error"
        return {"status": status, "message": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc()}


def _serve(conn):
    from mendbench import methods  # noqa: PLC0415

    for warm in (methods._import_mend, lambda: __import__("open3d")):
        try:
            warm()
        except Exception:  # noqa: BLE001
            pass  # reported by methods.availability in the parent
    while True:
        try:
            request = conn.recv()
        except EOFError:
            return
        if request is None:
            return
        if isinstance(request, dict):  # {"target": "module:function", "args": (...)}
            conn.send(call_target(request["target"], request["args"]))
        else:
            conn.send(call(*request))


class MethodServer:
    """A child process that runs method calls (see the module doc)."""

    def __init__(self):
        self._proc = None
        self._conn = None

    def _start(self):
        ctx = mp.get_context("spawn")
        parent, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(child,), daemon=True)
        self._proc.start()
        child.close()
        self._conn = parent

    def _stop(self):
        if self._proc is not None:
            if self._proc.is_alive():
                self._proc.kill()
            self._proc.join()
        self._proc = self._conn = None

    def run(self, name, positions, normals, oracle=None, timeout=900.0) -> dict:
        """One method of :mod:`methods` on a cloud (see :func:`call`)."""
        return self._request((name, positions, normals, oracle), timeout)

    def call(self, target: str, args: tuple, timeout=900.0) -> dict:
        """Any function ``"module:function"`` on ``args`` (see :func:`call_target`)."""
        return self._request({"target": target, "args": tuple(args)}, timeout)

    def _request(self, request, timeout) -> dict:
        if self._proc is None or not self._proc.is_alive():
            self._start()
        try:
            self._conn.send(request)
            if self._conn.poll(timeout):
                return self._conn.recv()
            self._stop()
            return {"status": "error", "message": f"timed out after {timeout:.0f} s"}
        except (EOFError, BrokenPipeError, ConnectionResetError):
            code = self._proc.exitcode if self._proc is not None else None
            self._stop()
            return {"status": "error", "message": f"child died (exit code {code})"}

    def close(self):
        if self._conn is not None:
            try:
                self._conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        if self._proc is not None:
            self._proc.join(5.0)
        self._stop()
