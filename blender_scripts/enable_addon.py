"""Enable the Mend add-on from the source tree: blender -b [--factory-startup] -P blender_scripts/enable_addon.py

Puts <repo>/addon on sys.path (the repository is found from this file's location), loads and
registers the ``mend`` add-on through addon_utils for this Blender session only (no
installation needed), checks that its classes are registered and prints a confirmation. Exits
non-zero when anything fails, so it can come first in a chain of ``-P`` scripts.

The add-on is not added to the user's preferences (``default_set=False``): a later Blender start,
or the preferences being saved, does not try to load ``mend`` from a path it no longer has. To
keep it enabled for good, install it (README: the extension zip, or a symlink into
``<scripts>/addons/``).
"""

import os
import sys
import traceback

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ADDON_DIR = os.path.join(REPO, "addon")


def main() -> int:
    if ADDON_DIR not in sys.path:
        sys.path.insert(0, ADDON_DIR)
    import addon_utils
    import bpy

    errors = []
    module = addon_utils.enable("mend", default_set=False, handle_error=lambda error: errors.append(error))
    if module is None or errors:
        if errors:
            traceback.print_exception(errors[0])
        print(f"Mend: could not enable the add-on from {ADDON_DIR}", file=sys.stderr)
        return 1
    if not hasattr(bpy.types, "MEND_PT_main") or not hasattr(bpy.ops.mend, "import_ply"):
        print("Mend: the add-on loaded but its classes are not registered", file=sys.stderr)
        return 1
    version = ".".join(map(str, module.bl_info["version"]))
    print(f"Mend {version} enabled from {os.path.dirname(module.__file__)} (this session only)")
    return 0


status = main()
if status:
    sys.exit(status)
