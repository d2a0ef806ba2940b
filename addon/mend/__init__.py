"""Mend: fills the holes of scanned point clouds with detail copied from the scan itself.

``import mend`` works in any Python with numpy (no Blender needed) and gives the bpy-free API
(:mod:`mend.api`). Inside Blender, ``mend.register()`` adds the add-on's operators and panels.
"""

bl_info = {
    "name": "Mend: detail-generating hole completion",
    "author": "Mend",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > Mend; File > Import/Export > PLY point cloud (Mend)",
    "description": "Detect and fill holes in scanned point clouds with plausible surface detail",
    "category": "Import-Export",
}

import importlib as _importlib  # noqa: E402
import sys as _sys  # noqa: E402


def _find_native():
    """The native module: ``mend/_native*.so`` in a source tree (scripts/setup.sh builds it
    there), else ``mend_native._native`` from the wheel the extension package installs (Blender
    installs an extension's wheels into its own site-packages, not into the add-on's folder)."""
    try:
        return _importlib.import_module(f"{__name__}._native")
    except ImportError as in_tree:
        try:
            native = _importlib.import_module("mend_native._native")
        except ImportError:
            raise in_tree from None
        _sys.modules[f"{__name__}._native"] = native
        return native


_native = _find_native()

from .api import *  # noqa: E402,F401,F403  (the public bpy-free API)
from .api import __all__  # noqa: E402,F401


def register():
    """Register the Blender add-on (operators, panels, properties). Needs bpy."""
    from . import addon

    addon.register()


def unregister():
    """Remove everything register() added."""
    from . import addon

    addon.unregister()
