"""Issue #23 through the CLI and the Python API: outputs are written atomically (a full disk never
costs the input or leaves a partial file), the file is written before anything is printed (a
closed stdout never costs it), inputs that cannot be read say why, numbers are parsed exactly,
and the input's own properties are never overwritten by Mend's.

The CLI is $MEND_CLI when set, else <repo>/build/bin/mend; CLI tests skip when it is missing.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import mend

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bad_input_corpus as corpus  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
CLI = Path(os.environ.get("MEND_CLI", REPO / "build" / "bin" / "mend"))
needs_cli = pytest.mark.skipif(not CLI.exists(), reason=f"{CLI} not built")


def _run(*args, timeout=300, **kwargs):
    return subprocess.run([str(CLI), *map(str, args)], capture_output=True, text=True, timeout=timeout, **kwargs)


@pytest.fixture
def sphere_file(tmp_path):
    path = tmp_path / "sphere.ply"
    corpus.write_cloud_ply(path, corpus.sphere_with_hole())
    return path


# --------------------------------------------------------------------------- a full file system


@pytest.fixture
def small_tmpfs(tmp_path):
    """A tmpfs of a given size, mounted in the test; skipped where mounting is not allowed."""
    mounted = []

    def mount(size_bytes):
        point = tmp_path / f"mnt{len(mounted)}"
        point.mkdir()
        run = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size_bytes}", "tmpfs", str(point)],
                             capture_output=True, text=True)
        if run.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here (needs root or CAP_SYS_ADMIN): {run.stderr.strip()}")
        mounted.append(point)
        return point

    yield mount
    for point in mounted:
        subprocess.run(["umount", "-l", str(point)], capture_output=True)


def _fill_the_rest(point):
    """Takes every free byte of the file system at `point`."""
    fd = os.open(point / "ballast", os.O_WRONLY | os.O_CREAT, 0o600)
    try:
        for size in (1 << 16, 4096, 1):
            try:
                while True:
                    os.write(fd, b"\0" * size)
            except OSError:
                pass
    finally:
        os.close(fd)


@needs_cli
@pytest.mark.parametrize("command", ["fill", "detect"])
def test_in_place_write_on_a_full_disk_keeps_the_input(small_tmpfs, sphere_file, command):
    point = small_tmpfs(4 * sphere_file.stat().st_size)
    scan = point / "scan.ply"
    shutil.copyfile(sphere_file, scan)
    original = scan.read_bytes()
    _fill_the_rest(point)
    run = _run(command, scan, "-o", scan, "-q")
    assert run.returncode == 4, (run.returncode, run.stderr)
    assert "No space left on device" in run.stderr
    assert run.stdout == "", "fill talked before the file was written"
    assert scan.read_bytes() == original, "the input was damaged"
    assert sorted(p.name for p in point.iterdir()) == ["ballast", "scan.ply"], "a partial file was left behind"


@needs_cli
def test_new_output_on_a_full_disk_leaves_no_partial_file(small_tmpfs, sphere_file):
    point = small_tmpfs(64 * 1024)
    _fill_the_rest(point)
    run = _run("fill", sphere_file, "-o", point / "out.ply", "-q")
    assert run.returncode == 4, (run.returncode, run.stderr)
    assert sorted(p.name for p in point.iterdir()) == ["ballast"]


def test_api_write_ply_on_a_full_disk_keeps_the_file(small_tmpfs, sphere_file):
    point = small_tmpfs(4 * sphere_file.stat().st_size)
    target = point / "scan.ply"
    shutil.copyfile(sphere_file, target)
    original = target.read_bytes()
    cloud = mend.read_ply(target)
    big = mend.PointCloud(positions=np.tile(cloud.positions, (8, 1)))
    _fill_the_rest(point)
    with pytest.raises(OSError, match="No space left on device"):
        mend.write_ply(target, big)
    assert target.read_bytes() == original
    assert sorted(p.name for p in point.iterdir()) == ["ballast", "scan.ply"]


@needs_cli
def test_unwritable_output_fails_before_any_work(tmp_path, sphere_file):
    run = _run("fill", sphere_file, "-o", tmp_path / "missing" / "out.ply")
    assert run.returncode == 4
    assert "detect" not in run.stderr, "the fill ran before the output was checked"
    run = _run("fill", sphere_file, "-o", tmp_path)  # a directory
    assert run.returncode == 4 and "is a directory" in run.stderr


@needs_cli
def test_in_place_fill_replaces_the_input_whole(tmp_path, sphere_file):
    scan = tmp_path / "scan.ply"
    shutil.copyfile(sphere_file, scan)
    os.chmod(scan, 0o640)
    run = _run("fill", scan, "-o", scan, "-q")
    assert run.returncode == 0, run.stderr
    result = mend.read_ply(scan)
    assert len(result) > len(corpus.sphere_with_hole()["positions"])
    assert (scan.stat().st_mode & 0o777) == 0o640
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scan.ply", "sphere.ply"]


# --------------------------------------------------------------------------- write before talk


@needs_cli
def test_a_closed_stdout_never_costs_the_output(tmp_path, sphere_file):
    out = tmp_path / "out.ply"
    process = subprocess.Popen([str(CLI), "fill", str(sphere_file), "-o", str(out)], stdout=subprocess.PIPE,
                               stderr=subprocess.DEVNULL)
    process.stdout.close()  # like `| head -0`: nobody reads the table
    assert process.wait(timeout=300) == 0, "killed by SIGPIPE" if process.returncode == -signal.SIGPIPE else None
    assert len(mend.read_ply(out)) > len(corpus.sphere_with_hole()["positions"])


@needs_cli
def test_fill_reports_after_writing(tmp_path, sphere_file):
    run = _run("fill", sphere_file, "-o", tmp_path / "out.ply")
    assert run.returncode == 0
    assert "0 failed" in run.stdout and " 1 filled" in run.stdout


# --------------------------------------------------------------------------- clear messages


@needs_cli
def test_unreadable_inputs_say_why(tmp_path, sphere_file):
    run = _run("fill", tmp_path, "-o", tmp_path / "o.ply")
    assert run.returncode == 3 and "is a directory" in run.stderr, run.stderr
    assert "bad_alloc" not in run.stderr and "out of memory" not in run.stderr
    run = _run("fill", tmp_path / "missing.ply", "-o", tmp_path / "o.ply")
    assert run.returncode == 3 and "No such file or directory" in run.stderr
    obj = tmp_path / "scan.obj"
    shutil.copyfile(sphere_file, obj)
    run = _run("info", obj)
    assert run.returncode == 3 and "holds a PLY file" in run.stderr


@needs_cli
def test_a_pipe_is_read(tmp_path, sphere_file):
    out = tmp_path / "out.ply"
    run = subprocess.run(["bash", "-c", f"'{CLI}' detect <(cat '{sphere_file}') -o '{out}' -q"], capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert len(mend.read_ply(out)) == len(corpus.sphere_with_hole()["positions"])


def test_tiny_ascii_floats_read(tmp_path):
    path = tmp_path / "tiny.ply"
    path.write_text("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                    "property float z\nend_header\n1e-50 2 3\n")
    cloud = mend.read_ply(path)
    assert cloud.positions[0].tolist() == [0.0, 2.0, 3.0]


# --------------------------------------------------------------------------- exact numbers


@needs_cli
@pytest.mark.parametrize("args, fragment", [
    (["--holes", "4294967296"], "--holes expects ids"),
    (["--holes", " 1"], "--holes expects ids"),
    (["--seed", "18446744073709551616"], "seed"),
    (["--seed", " -1"], "seed"),
    (["--seed", "-1"], "seed"),
    (["--seed", "0x10"], "seed"),
    (["--seed", "1.5"], "seed"),
    (["--threshold", " 0.5"], "threshold"),
    (["--threshold", "0x1p-1"], "threshold"),
    (["--link-radius", "1e300"], "link_radius"),
    (["--holes", "0", "--max-diameter", "1"], "cannot be combined"),
])
def test_numbers_are_parsed_exactly(tmp_path, sphere_file, args, fragment):
    run = _run("fill", sphere_file, "-o", tmp_path / "o.ply", *args)
    assert run.returncode == 2, (args, run.returncode, run.stderr)
    assert fragment in run.stderr
    assert not (tmp_path / "o.ply").exists()


@needs_cli
def test_sigint_while_reading_is_exit_5(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    process = subprocess.Popen([str(CLI), "fill", str(fifo), "-o", str(tmp_path / "o.ply")],
                               stderr=subprocess.PIPE, text=True)
    with open(fifo, "wb") as writer:  # the reader is blocked in read(): interrupt it there
        writer.write(b"ply\nformat ascii 1.0\n")
        writer.flush()
        time.sleep(0.5)
        process.send_signal(signal.SIGINT)
        time.sleep(0.2)
    assert process.wait(timeout=60) == 5, process.stderr.read()
    assert "interrupted" in process.stderr.read()


# --------------------------------------------------------------------------- Mend's columns never overwrite the input's


@needs_cli
@pytest.mark.parametrize("command, names", [("fill", ["filled", "hole_id", "detail"]),
                                             ("detect", ["hole_id", "boundary_probability"])])
def test_clashing_input_properties_are_kept(tmp_path, command, names):
    case = corpus.sphere_with_hole()
    n = len(case["positions"])
    columns = {name: np.linspace(-5, 5, n).astype(np.float64) for name in names}
    columns["filled_input"] = np.full(n, 7, np.int16)  # the first free name is the next one
    source = tmp_path / "in.ply"
    mend.write_ply(source, mend.PointCloud(case["positions"], case["normals"], columns))
    out = tmp_path / "out.ply"
    run = _run(command, source, "-o", out, "-q")
    assert run.returncode == 0, run.stderr
    result = mend.read_ply(out)
    for name in names:
        kept = "filled_input_2" if name == "filled" else f"{name}_input"
        assert f"'{name}' is kept as '{kept}'" in run.stderr
        assert result.attributes[kept].dtype == np.float64
        assert np.array_equal(result.attributes[kept][:n], columns[name])
    assert np.array_equal(result.attributes["filled_input"][:n], columns["filled_input"])
    names_in_file = [name for name, _ in result._ply.vertex_properties]
    assert names_in_file.index("hole_id_input") < names_in_file.index("hole_id")


# --------------------------------------------------------------------------- partial normals


@needs_cli
def test_partial_normals_are_kept_and_reported(tmp_path):
    case = corpus.sphere_with_hole()
    n = len(case["positions"])
    columns = {"nx": case["normals"][:, 0].copy(), "ny": case["normals"][:, 1].copy()}
    source = tmp_path / "in.ply"
    mend.write_ply(source, mend.PointCloud(case["positions"], None, columns))
    out = tmp_path / "out.ply"
    run = _run("fill", source, "-o", out, "-q")
    assert run.returncode == 0, run.stderr
    assert "no nz" in run.stderr
    result = mend.read_ply(out)
    assert result.normals is None
    for name in ("nx", "ny"):
        assert np.array_equal(result.attributes[name][:n].view(np.uint32), columns[name].view(np.uint32))
    assert len(result) > n
    # The API reads and writes them back as they are too.
    again = tmp_path / "again.ply"
    mend.write_ply(again, mend.read_ply(source))
    assert again.read_bytes() == source.read_bytes()
