"""blender_scripts/fill.py and render.py as a user runs them: a separate `blender -b
--factory-startup` process each (with the bpy module: `python SCRIPT -- ARGS`), checked through
exit codes and the files written.

Input files are written and output files parsed with test_addon's own PLY helpers (numpy
structured arrays), not with mend.read_ply/write_ply.
"""

import json
import os
import shutil
import subprocess
import sys

import bpy
import numpy as np
import pytest

import mend
from test_addon import read_vertex_table, write_binary_ply
from test_operators import sphere_with_cap_cut

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
FILL = os.path.join(REPO, "blender_scripts", "fill.py")
RENDER = os.path.join(REPO, "blender_scripts", "render.py")


#: Blender as a Python module (bpy from PyPI) has no blender binary and no window.
BPY_MODULE = not bpy.app.binary_path


def blender_command(script):
    """How a user runs ``script`` headless with this Blender."""
    if BPY_MODULE:
        return [sys.executable, script]
    return [bpy.app.binary_path, "-b", "--factory-startup", "--python", script]


def run_script(script, *args, timeout=300):
    env = dict(os.environ)
    addon_dir = os.path.dirname(os.path.dirname(os.path.abspath(mend.__file__)))
    if os.path.realpath(addon_dir) != os.path.realpath(os.path.join(REPO, "addon")):
        env["MEND_ADDON_DIR"] = addon_dir  # the suite runs another copy of the add-on
    else:
        env.pop("MEND_ADDON_DIR", None)  # the script must find <repo>/addon by itself
    command = [*blender_command(script), "--", *map(str, args)]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=env, cwd="/")


@pytest.fixture
def scan(tmp_path):
    positions, normals = sphere_with_cap_cut()
    count = len(positions)
    columns = {
        "x": positions[:, 0], "y": positions[:, 1], "z": positions[:, 2],
        "nx": normals[:, 0], "ny": normals[:, 1], "nz": normals[:, 2],
        "red": (np.arange(count) % 256).astype(np.uint8),
        "green": np.full(count, 7, np.uint8),
        "blue": np.full(count, 250, np.uint8),
        "gps_time": np.linspace(1e8, 2e8, count),
        "label": (np.arange(count) // 100).astype(np.int32),
    }
    path = tmp_path / "scan.ply"
    write_binary_ply(path, columns)
    return path, columns


def test_fill_script_writes_input_rows_unchanged_plus_new_points(tmp_path, scan):
    path, columns = scan
    out = tmp_path / "filled.ply"
    done = run_script(FILL, path, out, "--detail", "off", "--seed", 1)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "new points" in done.stdout
    written = read_vertex_table(out)
    count = len(columns["x"])
    total = len(written["x"])
    assert total > count
    for name, values in columns.items():
        assert written[name].dtype == values.dtype, name
        assert written[name][:count].tobytes() == values.tobytes(), name
    assert written["filled"][:count].sum() == 0 and written["filled"][count:].all()
    assert (written["hole_id"][count:] >= 0).all()
    assert written["z"][count:].min() > 0.6  # in the cap
    assert written["blue"][count:].min() == 250  # colour from the neighbours


def test_fill_script_selected_holes_and_options(tmp_path, scan):
    out = tmp_path / "filled.ply"
    done = run_script(FILL, scan[0], out, "--detail", "off", "--holes", "0", "--set", "attribute_k=2", "-q")
    assert done.returncode == 0, done.stdout + done.stderr
    assert len(read_vertex_table(out)["x"]) > len(scan[1]["x"])


def test_fill_script_missing_input(tmp_path):
    done = run_script(FILL, tmp_path / "missing.ply", tmp_path / "out.ply")
    assert done.returncode == 3 and "no such file" in done.stderr
    assert not (tmp_path / "out.ply").exists()


def test_fill_script_garbage_input(tmp_path):
    garbage = tmp_path / "garbage.ply"
    garbage.write_bytes(b"this is not a point cloud\n")
    done = run_script(FILL, garbage, tmp_path / "out.ply")
    assert done.returncode == 3 and "Cannot import" in done.stderr
    assert not (tmp_path / "out.ply").exists()


def test_fill_script_usage_errors(tmp_path, scan):
    assert run_script(FILL, scan[0]).returncode == 2  # no output
    assert run_script(FILL, scan[0], tmp_path / "o.ply", "--detail", "maybe").returncode == 2
    assert run_script(FILL, scan[0], tmp_path / "o.ply", "--set", "nonsense=1").returncode == 2
    done = run_script(FILL, scan[0], tmp_path / "o.ply", "--holes", "99", "--detail", "off")
    assert done.returncode == 3 and "no loop with id 99" in done.stderr


def test_fill_script_unwritable_output(tmp_path, scan):
    done = run_script(FILL, scan[0], tmp_path / "no" / "such" / "dir" / "out.ply", "--detail", "off")
    assert done.returncode == 4, done.stdout + done.stderr



def test_render_script_writes_before_after_and_attribute_images(tmp_path, scan):
    filled = tmp_path / "filled.ply"
    assert run_script(FILL, scan[0], filled, "--detail", "off", "-q").returncode == 0
    prefix = tmp_path / "shot"
    done = run_script(RENDER, filled, prefix, "--attribute", "hole_id", "--size", "160x120", "--samples", "2")
    assert done.returncode == 0, done.stdout + done.stderr
    for suffix in ("before", "after", "hole_id"):
        image = tmp_path / f"shot_{suffix}.png"
        assert image.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", suffix
    assert run_script(RENDER, filled, prefix, "--attribute", "no_such").returncode == 3
    assert run_script(RENDER, tmp_path / "missing.ply", prefix).returncode == 3
    assert run_script(RENDER, filled).returncode == 2

# --------------------------------------------------------------------------- the modal path, with a window

UI_PROBE = r'''
import json, sys, time
sys.path[:0] = [ADDON_DIR, TESTS_DIR]
import bpy
import numpy as np
import mend
from mend import jobs
from test_operators import make_cloud_object, snapshot

mend.register()
results, state = {}, {"phase": "detect"}


def override():
    window = bpy.context.window_manager.windows[0]
    area = next(a for a in window.screen.areas if a.type == "VIEW_3D")
    return dict(window=window, area=area, region=next(r for r in area.regions if r.type == "WINDOW"))


def invoke(operator):
    with bpy.context.temp_override(**override()):
        return sorted(getattr(bpy.ops.mend, operator)("INVOKE_DEFAULT"))


concluded = []
original = jobs.JobOperator._conclude
jobs.JobOperator._conclude = lambda self, context, job: concluded.append(original(self, context, job)) or concluded[-1]
started = []
original_start = jobs.Job.start
jobs.Job.start = lambda self: started.append(self) or original_start(self)


def step():
    try:
        phase = state["phase"]
        if phase == "detect":
            obj = make_cloud_object()
            state["before"] = snapshot(obj)
            results["detect_invoke"] = invoke("detect_holes")
            results["unchanged_while_running"] = snapshot(obj) == state["before"]
            state.update(phase="detect_wait", t=time.time())
        elif phase == "detect_wait" and concluded:
            obj = bpy.data.objects["scan"]
            results["detect_result"], results["loops"] = sorted(concluded.pop()), len(obj.mend.loops)
            obj.mend.hole_choice, obj.mend.detail = "ALL", False
            state["count"] = len(obj.data.vertices)
            results["fill_invoke"] = invoke("fill_holes")
            state["phase"] = "fill_wait"
        elif phase == "fill_wait" and concluded:
            results["fill_result"] = sorted(concluded.pop())
            results["added"] = len(bpy.data.objects["scan"].data.vertices) - state["count"]
            with bpy.context.temp_override(**override()):
                bpy.ops.ed.undo()
            results["count_after_undo"] = len(bpy.data.objects["scan"].data.vertices)
            results["count_before_fill"] = state["count"]
            rng = np.random.default_rng(0)
            big = rng.normal(size=(400000, 3)).astype(np.float32)
            big /= np.linalg.norm(big, axis=1, keepdims=True)
            obj = mend.bridge.object_from_cloud(mend.PointCloud(positions=big), name="big")
            bpy.context.view_layer.objects.active = obj
            state["big"] = snapshot(obj)
            results["big_invoke"] = invoke("detect_holes")
            state["phase"] = "escape"
            return 0.3
        elif phase == "escape":
            window = bpy.context.window_manager.windows[0]
            window.event_simulate(type="ESC", value="PRESS")
            window.event_simulate(type="ESC", value="RELEASE")
            state["phase"] = "escape_wait"
        elif phase == "escape_wait" and concluded:
            results["big_result"] = sorted(concluded.pop())
            results["big_cancelled"] = started[-1].cancelled
            results["big_unchanged"] = snapshot(bpy.data.objects["big"]) == state["big"]
            state["phase"] = "quit"
        elif phase == "quit" or time.time() - state.setdefault("t0", time.time()) > 120:
            json.dump(results, open(RESULTS, "w"))
            bpy.ops.wm.quit_blender()
            return None
    except Exception:
        import traceback
        results["error"] = traceback.format_exc()
        state["phase"] = "quit"
    return 0.05


bpy.app.timers.register(step, first_interval=1.0, persistent=True)
'''


@pytest.mark.skipif(shutil.which("xvfb-run") is None or BPY_MODULE, reason="needs xvfb-run and a Blender binary for a window")
def test_modal_operators_in_a_window(tmp_path):
    """The real modal path (invoke -> worker thread -> timer -> results), undo through the UI
    undo stack and Esc through the event system, in a Blender window on a virtual display."""
    addon_dir = os.path.dirname(os.path.dirname(os.path.abspath(mend.__file__)))
    results = tmp_path / "results.json"
    probe = tmp_path / "probe.py"
    probe.write_text(f"ADDON_DIR = {addon_dir!r}\nTESTS_DIR = {HERE!r}\nRESULTS = {str(results)!r}\n" + UI_PROBE)
    command = ["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", bpy.app.binary_path, "--factory-startup",
               "--enable-event-simulate", "--python", str(probe)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=str(tmp_path))
    assert results.exists(), done.stdout[-3000:] + done.stderr[-3000:]
    outcome = json.loads(results.read_text())
    assert "error" not in outcome, outcome["error"]
    assert outcome["detect_invoke"] == ["RUNNING_MODAL"] and outcome["unchanged_while_running"]
    assert outcome["detect_result"] == ["FINISHED"] and outcome["loops"] >= 1
    assert outcome["fill_invoke"] == ["RUNNING_MODAL"] and outcome["fill_result"] == ["FINISHED"]
    assert outcome["added"] > 0
    assert outcome["count_after_undo"] == outcome["count_before_fill"]
    assert outcome["big_invoke"] == ["RUNNING_MODAL"] and outcome["big_result"] == ["CANCELLED"]
    assert outcome["big_cancelled"] and outcome["big_unchanged"]


def _orange_pixels(path) -> int:
    """Pixels of the "filled" orange (bright, red over green over blue) in a PNG."""
    image = bpy.data.images.load(str(path))
    try:
        pixels = np.array(image.pixels[:], dtype=np.float32).reshape(-1, 4)
    finally:
        bpy.data.images.remove(image)
    r, g, b = pixels[:, 0], pixels[:, 1], pixels[:, 2]
    return int(((r > 0.5) & (g < 0.8 * r) & (g > 1.5 * b)).sum())


@pytest.mark.skipif(not BPY_MODULE and shutil.which("xvfb-run") is None, reason="Blender 3.4's Workbench needs a display")
def test_solid_view_picture_shows_the_new_points_in_orange(tmp_path, scan):
    """render.py --engine workbench is the Solid view coloured by Attribute: the new points of
    the "after" picture are orange, the "before" picture has points and no orange."""
    filled = tmp_path / "filled.ply"
    assert run_script(FILL, scan[0], filled, "--detail", "off", "-q").returncode == 0
    prefix = tmp_path / "solid"
    args = [filled, prefix, "--attribute", "filled", "--engine", "workbench", "--size", "200x150"]
    if BPY_MODULE:
        done = run_script(RENDER, *args)
    else:
        command = ["xvfb-run", "-a", *blender_command(RENDER), "--", *map(str, args)]
        done = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd="/")
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    after, before = _orange_pixels(f"{prefix}_after.png"), _orange_pixels(f"{prefix}_before.png")
    assert after > 100 and before == 0, (after, before)
    image = bpy.data.images.load(f"{prefix}_before.png")
    pixels = np.array(image.pixels[:], dtype=np.float32).reshape(-1, 4)
    background = pixels[0, :3]
    assert (np.abs(pixels[:, :3] - background).max(axis=1) > 0.1).sum() > 1000  # the points are drawn
