"""The README's install routes, each as a user takes it, in separate Blender processes with
their own empty user folders (BLENDER_USER_CONFIG / _SCRIPTS / _RESOURCES):

* ``blender --python blender_scripts/enable_addon.py`` enables Mend for the session only: saving
  the preferences afterwards does not record it;
* for development, a symlink ``<scripts>/addons/mend`` -> ``addon/mend``, enabled once, is
  loaded again by the next Blender start;
* the extension zip (``bash scripts/package.sh`` -> dist/mend-<version>.zip) installs the way
  Blender 4.2+ installs extensions (``bpy.ops.extensions.package_install_files``), enables,
  imports, detects, fills and exports, with the native module from its own wheel;
* that wheel's module loads and detects holes with Debian's OpenVDB, TBB, boost, Imath and
  log4cplus made unreadable (bind mounts of /dev/null in a private mount namespace).
"""

import glob
import json
import os
import re
import shutil
import subprocess
import sys
import zipfile

import bpy
import numpy as np
import pytest

from test_addon import read_vertex_table, write_binary_ply
from test_headless import BPY_MODULE, REPO
from clouds import sphere_with_cap_cut

ENABLE = os.path.join(REPO, "blender_scripts", "enable_addon.py")
VERSION = re.search(r"project\(mend VERSION ([0-9.]+)", open(os.path.join(REPO, "CMakeLists.txt")).read()).group(1)
ZIP = os.environ.get("MEND_EXTENSION_ZIP") or os.path.join(REPO, "dist", f"mend-{VERSION}.zip")
#: Debian's shared libraries the in-tree module links; the wheel must bring its own copies.
DEBIAN_LIBRARIES = ("libopenvdb", "libtbb", "libboost_", "libImath", "liblog4cplus")
EXTENSIONS = bpy.app.version >= (4, 2, 0)


def user_folders(tmp_path) -> dict:
    """An environment whose Blender user folders are new, empty folders under tmp_path."""
    env = dict(os.environ)
    for name in ("config", "scripts", "resources", "datafiles"):
        folder = tmp_path / f"user_{name}"
        folder.mkdir(exist_ok=True)
        env[f"BLENDER_USER_{name.upper()}"] = str(folder)
    env.pop("MEND_ADDON_DIR", None)
    return env


def blender(code: str, env, *scripts, timeout=300):
    """Run Python ``code`` in a new Blender process that reads the user's preferences (no
    --factory-startup), after the scripts ``scripts``; returns the CompletedProcess."""
    if BPY_MODULE:
        prelude = "".join(f"exec(compile(open({s!r}).read(), {s!r}, 'exec'), {{'__file__': {s!r}, '__name__': '__main__'}})\n"
                          for s in scripts)
        command = [sys.executable, "-c", "import bpy\n" + prelude + code]
    else:
        command = [bpy.app.binary_path, "-b", "--python-exit-code", "1"]
        for script in scripts:
            command += ["--python", script]
        command += ["--python-expr", code]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=env, cwd="/")


def result_of(done) -> dict:
    """The JSON line ``MEND_RESULT {...}`` a process printed."""
    for line in done.stdout.splitlines():
        if line.startswith("MEND_RESULT "):
            return json.loads(line[len("MEND_RESULT "):])
    raise AssertionError(f"no result (exit {done.returncode}):\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}")


PROBE = """
import json, bpy, addon_utils
print("MEND_RESULT " + json.dumps({
    "enabled": sorted(addon.module for addon in bpy.context.preferences.addons),
    "registered": hasattr(bpy.types, "MEND_PT_main"),
    "files": sorted(getattr(__import__(m), "__file__", "") or "" for m in ("mend",) if m in __import__("sys").modules),
}))
"""


def test_enable_addon_script_does_not_write_the_preferences(tmp_path):
    env = user_folders(tmp_path)
    done = blender("import bpy; bpy.ops.wm.save_userpref(); print('MEND_RESULT ' + __import__('json').dumps("
                   "{'registered': hasattr(bpy.types, 'MEND_PT_main')}))", env, ENABLE)
    assert result_of(done)["registered"], done.stdout + done.stderr
    saved = glob.glob(os.path.join(env["BLENDER_USER_CONFIG"], "userpref.blend"))
    assert saved, "the preferences were not saved: the test would prove nothing"
    after = result_of(blender(PROBE, env))
    assert "mend" not in after["enabled"] and not after["registered"]


def test_symlink_into_scripts_addons_stays_enabled(tmp_path):
    env = user_folders(tmp_path)
    addons = os.path.join(env["BLENDER_USER_SCRIPTS"], "addons")
    os.makedirs(addons)
    os.symlink(os.path.join(REPO, "addon", "mend"), os.path.join(addons, "mend"))
    enable = ("import addon_utils, bpy, json\n"
              "module = addon_utils.enable('mend', default_set=True)\n"
              "bpy.ops.wm.save_userpref()\n"
              "print('MEND_RESULT ' + json.dumps({'file': module.__file__ if module else None}))\n")
    first = result_of(blender(enable, env))
    assert first["file"] == os.path.join(addons, "mend", "__init__.py")
    if BPY_MODULE and bpy.app.version < (4, 5, 0):
        pytest.skip("the bpy 4.2 module crashes in wm.read_userpref, with or without Mend: no next start to check")
    # The next start loads it from the preferences by itself (the bpy module loads the enabled
    # add-ons when the preferences are read, as Blender does at start).
    code = ("import bpy\n" + ("bpy.ops.wm.read_userpref()\n" if BPY_MODULE else "") + PROBE)
    after = result_of(blender(code, env))
    assert "mend" in after["enabled"] and after["registered"], after


INSTALL = r"""
import json, os, sys, time
import bpy
import numpy as np

zip_path, scan, out = sys.argv[-3:] if "--" not in sys.argv else sys.argv[sys.argv.index("--") + 1:]
started = time.perf_counter()
result = {}
bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
result["enabled"] = sorted(addon.module for addon in bpy.context.preferences.addons)
result["registered"] = hasattr(bpy.types, "MEND_PT_main")
package = sys.modules["bl_ext.user_default.mend"]
result["package_file"] = package.__file__
result["native_file"] = sys.modules["bl_ext.user_default.mend._native"].__file__
bpy.ops.mend.import_ply(filepath=scan)
obj = bpy.context.view_layer.objects.active
count = len(obj.data.vertices)
obj.mend.detail = False
result["detect"] = sorted(bpy.ops.mend.detect_holes())
result["loops"] = len(obj.mend.loops)
obj.mend.hole_choice = "ALL"
result["fill"] = sorted(bpy.ops.mend.fill_holes())
result["added"] = len(obj.data.vertices) - count
result["export"] = sorted(bpy.ops.mend.export_ply(filepath=out))
maps = open("/proc/self/maps").read().split("\n")
result["libraries"] = sorted({line.split()[-1] for line in maps if ".so" in line and "/" in line})
print("MEND_RESULT " + json.dumps(result))
"""


def _scan(tmp_path):
    positions, normals = sphere_with_cap_cut()
    path = tmp_path / "scan.ply"
    write_binary_ply(path, {"x": positions[:, 0], "y": positions[:, 1], "z": positions[:, 2],
                            "nx": normals[:, 0], "ny": normals[:, 1], "nz": normals[:, 2]})
    return path, len(positions)


def _the_zip():
    if not os.path.isfile(ZIP):
        pytest.fail(f"{ZIP} is missing: run bash scripts/package.sh first")
    return ZIP


@pytest.mark.skipif(not EXTENSIONS, reason="extensions exist from Blender 4.2 on")
def test_extension_zip_installs_enables_and_fills(tmp_path):
    zip_path = _the_zip()
    env = user_folders(tmp_path)
    scan, count = _scan(tmp_path)
    out = tmp_path / "filled.ply"
    script = tmp_path / "install.py"
    script.write_text(INSTALL)
    if BPY_MODULE:
        command = [sys.executable, str(script), zip_path, str(scan), str(out)]
    else:
        command = [bpy.app.binary_path, "-b", "--python-exit-code", "1", "--python", str(script), "--",
                   zip_path, str(scan), str(out)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=600, env=env, cwd="/")
    result = result_of(done)
    assert result["registered"] and "bl_ext.user_default.mend" in result["enabled"]
    extensions = os.path.realpath(env["BLENDER_USER_RESOURCES"])
    assert os.path.realpath(result["package_file"]).startswith(extensions)
    native = os.path.realpath(result["native_file"])
    assert native.startswith(extensions) and "/mend_native/" in native, native  # from the wheel
    assert result["detect"] == ["FINISHED"] and result["loops"] >= 1
    assert result["fill"] == ["FINISHED"] and result["added"] > 50
    written = read_vertex_table(out)
    assert len(written["x"]) == count + result["added"]
    assert written["filled"][:count].sum() == 0 and written["filled"][count:].all()
    assert written["z"][count:].min() > 0.6  # the new points close the cut cap
    debian = [path for path in result["libraries"]
              if path.startswith("/usr/lib") and any(name in os.path.basename(path) for name in DEBIAN_LIBRARIES)]
    assert debian == [], debian


def _masked(command, env):
    """Run ``command`` in a private mount namespace in which Debian's OpenVDB, TBB, boost, Imath
    and log4cplus libraries are /dev/null."""
    libraries = sorted(path for pattern in DEBIAN_LIBRARIES
                       for path in glob.glob(f"/usr/lib/x86_64-linux-gnu/{pattern}*.so*")
                       if os.path.isfile(path) and not os.path.islink(path))
    assert any("libopenvdb" in path for path in libraries), "Debian's OpenVDB is not installed: nothing to hide"
    mounts = " && ".join(f"mount --bind /dev/null {path}" for path in libraries)
    return subprocess.run(["unshare", "-m", "sh", "-c", f'{mounts} && exec "$@"', "masked", *command],
                          capture_output=True, text=True, timeout=300, env=env, cwd="/")


LOAD = r"""
import json, sys
sys.path[:0] = sys.argv[1:]
import numpy as np
import mend
sys.path.insert(0, sys.argv[-1])
from clouds import sphere_with_cap_cut
positions, normals = sphere_with_cap_cut()
detection = mend.detect_holes(positions, normals)
print("MEND_RESULT " + json.dumps({"native": mend._native.__file__, "loops": len(detection.loops)}))
"""


@pytest.mark.skipif(shutil.which("unshare") is None or os.geteuid() != 0, reason="needs root and unshare(1)")
def test_bundled_module_loads_without_debian_libraries(tmp_path):
    with zipfile.ZipFile(_the_zip()) as archive:
        archive.extractall(tmp_path / "mend")
        wheels = [name for name in archive.namelist() if name.startswith("wheels/") and name.endswith(".whl")]
    assert len(wheels) == 1, wheels
    with zipfile.ZipFile(tmp_path / "mend" / wheels[0]) as wheel:
        wheel.extractall(tmp_path / "site")
        bundled = [name for name in wheel.namelist() if name.startswith("mend_native.libs/")]
    assert any("libopenvdb" in name for name in bundled) and any("libtbb" in name for name in bundled), bundled
    script = tmp_path / "load.py"
    script.write_text(LOAD)
    tests = os.path.dirname(os.path.abspath(__file__))
    python = "/usr/bin/python3"  # Debian's 3.11 with numpy: the wheel's ABI, no Blender needed
    env = dict(os.environ, PYTHONNOUSERSITE="1")
    # The in-tree module links Debian's libraries: with them masked it must fail to load ...
    control = _masked([python, "-c", f"import sys; sys.path.insert(0, {os.path.join(REPO, 'addon')!r}); import mend"], env)
    if control.returncode != 0 and "cannot" not in control.stderr + control.stdout and "ImportError" not in control.stderr:
        pytest.skip(f"cannot make a private mount namespace here: {control.stderr[-500:]}")
    assert control.returncode != 0 and "ImportError" in control.stderr, control.stderr[-2000:]
    # ... while the wheel's module loads and detects the hole.
    done = _masked([python, str(script), str(tmp_path / "site"), str(tmp_path), tests], env)
    result = result_of(done)
    assert result["native"].startswith(str(tmp_path / "site" / "mend_native"))
    assert result["loops"] >= 1
