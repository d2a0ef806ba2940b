#!/usr/bin/python3
"""Cross-checks the benchmark's scorer against the independent reference scorer
(``../shared/reference/holebench.py``) on the very same cut and fill.

    /usr/bin/python3 bench/crosscheck.py [--models bunny armadillo sphere] [--seeds 1 2]
        [--radius 0.1] [--holes 1] [--cmd 'build/bin/mend fill {inp} -o {out} -q']

For each model and seed the reference cuts its holes, runs the command and scores the output,
keeping its input and output clouds (``--keep``); the same two clouds are then scored by
:func:`mendbench.metrics.score`, with the cut recovered from them (the removed vertices are the
true vertices missing from the input). Prints both scores side by side with their ratio. Where
the two definitions differ on purpose (see docs/benchmarks.md) the ratio is not expected to be 1;
everywhere else it should be within a few percent."""

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))

from mendbench import holes, mesh, metrics  # noqa: E402

REFERENCE = REPO.parent / "shared" / "reference" / "holebench.py"
MODEL_FILES = {"bunny": mesh.BUNNY_OBJ, **{n: str(mesh.CORPUS / f"{n}.obj") for n in
                                           ("armadillo", "lion", "elephant", "face", "camelhead", "arm", "fertility",
                                            "beetle", "screwdriver", "bumpy-cube", "decimated-max",
                                            "decimated-knight")}}
# (reference key, our key, where the two definitions differ on purpose). Both score an added
# point as a fill of the cut holes when it is near them: the reference when it lies within 3 S
# of a removed vertex, this benchmark when its nearest true vertex is a removed one (so a point
# far off the surface over a hole counts as that fill's error here, as surface "elsewhere"
# there); the relief's sign is taken along the true normal here, along an eigenvector of
# arbitrary sign there.
FAR = "far-off points over a hole"
PAIRS = [("spacing", "spacing", ""), ("expected", "removed", ""), ("added", "added", FAR),
         ("comp_cov", "coverage", FAR), ("acc_max", "max_error", FAR), ("acc_mean", "mean_error", FAR),
         ("acc_rms", "rms_error", FAR), ("lowpass_mean", "lowpass_error", FAR),
         ("detail_ratio", "detail_ratio", FAR), ("relief_w1", "relief_distance", "relief sign; " + FAR),
         ("spectrum_dist", "spectrum_distance", "relief sign; " + FAR), ("elsewhere_off", "phantom", FAR)]


def read_cloud(path: Path) -> np.ndarray:
    """x, y, z of a binary little-endian PLY of float32 vertex properties (what the reference and
    `mend fill` write)."""
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    head = data[:end].decode("ascii").splitlines()
    count = next(int(line.split()[2]) for line in head if line.startswith("element vertex"))
    props = [line.split() for line in head if line.startswith("property")]
    types = {"float": "<f4", "uchar": "u1", "int": "<i4", "double": "<f8", "uint": "<u4"}
    dt = np.dtype([(p[2], types[p[1]]) for p in props])
    arr = np.frombuffer(data, dt, count, end)
    return np.stack([arr["x"], arr["y"], arr["z"]], 1).astype(np.float64)


def reference_mesh(path: str) -> mesh.Mesh:
    """The model as the reference normalises it (float64, unit box, its clean-up)."""
    v, f = mesh.clean(*mesh.read_obj(path))
    lo, hi = v.min(0), v.max(0)
    return mesh.Mesh(Path(path).stem, (v - lo) / (hi - lo).max(), f)


def recover_cut(m: mesh.Mesh, inp: np.ndarray, radius: float) -> holes.Cut:
    """The cut whose input is ``inp``: removed = the true vertices not in it (float32-exact),
    one hole per connected piece of them along the mesh edges."""
    from scipy.sparse.csgraph import connected_components  # noqa: PLC0415

    key = {tuple(p) for p in inp.astype(np.float32).tolist()}
    v32 = m.vertices.astype(np.float32)
    present = np.fromiter((tuple(p) in key for p in v32.tolist()), dtype=bool, count=len(v32))
    removed, keep = np.flatnonzero(~present), np.flatnonzero(present)
    graph = holes.edge_graph(m.vertices, m.faces)[removed][:, removed]
    _, label = connected_components(graph, directed=False)
    seeds = np.array([removed[label == k][0] for k in range(label.max() + 1)], dtype=np.int64)
    return holes.Cut(m, radius, seeds, keep, removed, label.astype(np.int64))


def model_file(model: str, work: Path) -> str:
    """The model's OBJ file: the original for a real model, else the benchmark's mesh written out."""
    if model in MODEL_FILES:
        return MODEL_FILES[model]
    m = mesh.load(model)
    path = work / f"{model}.obj"
    with open(path, "w") as fh:
        fh.write("".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in m.vertices.tolist()))
        fh.write("".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in m.faces.tolist()))
    return str(path)


def check(model: str, seed: int, radius: float, count: int, cmd: str, oracle: bool = False) -> list:
    """Both scorers on the reference's cut of a benchmark model (see check_file)."""
    work = Path(tempfile.mkdtemp(prefix=f"crosscheck-{model}-"))
    return check_file(model_file(model, work), seed, radius, count, cmd, oracle, work, model)


def check_file(path: str, seed: int, radius: float, count: int, cmd: str, oracle: bool = False,
               work: Path | None = None, model: str | None = None) -> list:
    """Runs the reference on the mesh file (its cut, the command, its scores), scores the clouds
    it kept with this benchmark's scorer and returns one row per score of PAIRS: (model, seed,
    reference key, its value, our key, our value, ours / reference, where they differ)."""
    work = work or Path(tempfile.mkdtemp(prefix="crosscheck-"))
    model = model or Path(path).stem
    out = subprocess.run(["/usr/bin/python3", str(REFERENCE), path, "--radius", str(radius),
                          "--holes", str(count), "--seed", str(seed), "--cmd", cmd, "--keep", str(work)]
                         + (["--oracle"] if oracle else []), capture_output=True, text=True, cwd=REPO)
    if out.returncode != 0:
        raise RuntimeError(f"reference failed on {path}: {out.stdout[-500:]} {out.stderr[-500:]}")
    ref = json.loads(out.stdout)
    m = reference_mesh(path)
    inp = read_cloud(work / "input.ply")
    cut = recover_cut(m, inp, radius)
    output = read_cloud(work / "output.ply")
    filled = np.zeros(len(output), dtype=np.uint8)
    filled[len(inp):] = 1
    ours = metrics.score(cut, output, filled)
    rows = []
    for rk, ok, differs in PAIRS:
        a, b = ref.get(rk), ours.get(ok)
        ratio = b / a if isinstance(a, (int, float)) and isinstance(b, (int, float)) and a else float("nan")
        rows.append((model, seed, rk, a, ok, b, ratio, differs))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--models", nargs="+", default=["sphere", "bunny", "armadillo"],
                    choices=sorted(set(MODEL_FILES) | set(mesh.names("procedural"))))
    ap.add_argument("--oracle", action="store_true", help="score the removed vertices themselves (both: ideal values)")
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2])
    ap.add_argument("--radius", type=float, default=0.1)
    ap.add_argument("--holes", type=int, default=1)
    ap.add_argument("--cmd", default=f"{REPO / 'build' / 'bin' / 'mend'} fill {{inp}} -o {{out}} -q")
    args = ap.parse_args(argv)
    print("| model | seed | reference | value | ours | value | ours / reference | definitions differ in |")
    print("|---|---|---|---|---|---|---|---|")
    for model in args.models:
        for seed in args.seeds:
            for model_, seed_, rk, a, ok, b, ratio, differs in check(model, seed, args.radius, args.holes, args.cmd, args.oracle):
                fa = f"{a:.4g}" if isinstance(a, (int, float)) else str(a)
                fb = f"{b:.4g}" if isinstance(b, (int, float)) else str(b)
                print(f"| {model_} | {seed_} | {rk} | {fa} | {ok} | {fb} | {ratio:.3f} | {differs or '-'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
