"""Blender registration of Mend: CLASSES from each module, registered in a loop.

Imported lazily by ``mend.register()`` so that ``import mend`` stays free of bpy.
"""

import bpy
from bpy.props import PointerProperty

from . import io_ply, operators, panels, properties

CLASSES = (*properties.CLASSES, *io_ply.CLASSES, *operators.CLASSES, *panels.CLASSES)
MENUS = io_ply.MENUS  # (menu class, draw function)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Object.mend = PointerProperty(type=properties.MendObjectSettings)
    for menu, draw in MENUS:
        menu.append(draw)


def unregister():
    for menu, draw in reversed(MENUS):
        menu.remove(draw)
    if hasattr(bpy.types.Object, "mend"):
        del bpy.types.Object.mend
    for cls in reversed(CLASSES):
        if cls.is_registered:
            bpy.utils.unregister_class(cls)
