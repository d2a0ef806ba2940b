"""Per-object Mend settings: ``Object.mend`` (a PointerProperty, saved with the .blend).

Only parameters that an operator really uses live here; the detection and fill parameters
arrive with the operators that use them.
"""

import bpy
from bpy.props import IntProperty


class MendObjectSettings(bpy.types.PropertyGroup):
    """Mend parameters of one point-cloud object."""

    normal_k: IntProperty(
        name="Neighbours",
        description="Number of nearest neighbours fitted for each normal (mend.compute_normals k)",
        default=16,
        min=3,
        soft_max=64,
        max=512,
    )


CLASSES = (MendObjectSettings,)
