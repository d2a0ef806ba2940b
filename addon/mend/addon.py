"""Blender registration of Mend: CLASSES from each module, registered in a loop.

Imported lazily by ``mend.register()`` so that ``import mend`` stays free of bpy.
"""

import atexit

import bpy
from bpy.props import PointerProperty

from . import io_ply, operators, panels, properties

CLASSES = (*properties.CLASSES, *io_ply.CLASSES, *operators.CLASSES, *panels.CLASSES)
MENUS = io_ply.MENUS  # (menu class, draw function)


_exit_hook = []


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Object.mend = PointerProperty(type=properties.MendObjectSettings)
    for menu, draw in MENUS:
        menu.append(draw)
    if not bpy.app.binary_path and not _exit_hook:
        # Blender as a Python module (bpy from PyPI) shuts down in an atexit handler; with Mend's
        # operators still registered then, 4.5 hangs and 4.2 crashes at exit. Handlers run last
        # in, first out, so this one (registered after bpy's) unregisters Mend before that.
        atexit.register(_unregister_at_exit)
        _exit_hook.append(True)


def _unregister_at_exit():
    if hasattr(bpy.types, "MEND_PT_main"):
        unregister()


def unregister():
    for menu, draw in reversed(MENUS):
        menu.remove(draw)
    if hasattr(bpy.types.Object, "mend"):
        del bpy.types.Object.mend
    for cls in reversed(CLASSES):
        if cls.is_registered:
            bpy.utils.unregister_class(cls)
