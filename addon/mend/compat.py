"""What differs between the Blender versions Mend runs on (3.4, 4.2 LTS, 4.5 LTS, 5.0), decided
in one place so the rest of the add-on has a single code path.

* Node-group sockets: 4.0 replaced ``NodeTree.inputs/outputs.new`` by
  ``NodeTree.interface.new_socket``; socket subtypes (distance) became a property of the socket.
* Principled BSDF: 4.0 renamed the "Emission" input to "Emission Color".
* Normals of loose vertices: from 4.1 the point attribute may be called ``normal`` (Blender's own
  PLY importer writes that name); 3.4 reserves the name, so Mend uses ``mend_normal`` there.
* Node trees of materials and worlds: 5.0 makes them always (``use_nodes`` is deprecated).
* Render engines: EEVEE is ``BLENDER_EEVEE_NEXT`` in 4.2 to 4.5 and ``BLENDER_EEVEE`` elsewhere.
"""

from __future__ import annotations

import bpy

VERSION = tuple(bpy.app.version)
HAS_NODE_INTERFACE = VERSION >= (4, 0, 0)
NORMAL_ATTRIBUTE = "normal" if VERSION >= (4, 1, 0) else "mend_normal"
#: Names read as normals on import, in order of preference.
NORMAL_NAMES = ("normal", "mend_normal")


def new_group_socket(group, in_out: str, socket_type: str, name: str, subtype: str | None = None):
    """Add a socket to a node group's interface; ``in_out`` is "INPUT" or "OUTPUT", ``socket_type``
    a base type such as "NodeSocketFloat", ``subtype`` e.g. "DISTANCE" (None: none)."""
    if HAS_NODE_INTERFACE:
        socket = group.interface.new_socket(name=name, in_out=in_out, socket_type=socket_type)
        if subtype is not None and hasattr(socket, "subtype"):
            socket.subtype = subtype
        return socket
    sockets = group.inputs if in_out == "INPUT" else group.outputs
    if subtype == "DISTANCE" and socket_type == "NodeSocketFloat":
        socket_type = "NodeSocketFloatDistance"
    return sockets.new(socket_type, name)


def group_inputs(group) -> dict:
    """Input sockets of a node group's interface by name."""
    if HAS_NODE_INTERFACE:
        return {item.name: item for item in group.interface.items_tree
                if item.item_type == "SOCKET" and item.in_out == "INPUT"}
    return {socket.name: socket for socket in group.inputs}


def enabled_output(node, name: str):
    """The enabled output socket ``name`` of a node (some nodes, e.g. Named Attribute in 3.4,
    have one disabled output of that name per data type)."""
    return next(socket for socket in node.outputs if socket.name == name and socket.enabled)


def emission_color_input(shader):
    """The emission colour input of a Principled BSDF node."""
    inputs = shader.inputs
    return inputs["Emission Color"] if "Emission Color" in inputs else inputs["Emission"]


def set_active_color(attributes, attribute) -> None:
    """Make ``attribute`` the colour shown in Solid view (Attribute) and rendered by default."""
    attributes.active_color = attribute
    index = attributes.active_color_index
    if hasattr(attributes, "render_color_index"):
        attributes.render_color_index = index
    if hasattr(attributes, "default_color_name"):
        attributes.default_color_name = attribute.name


def use_nodes(datablock) -> None:
    """Give a material or world its node tree (5.0: it always has one)."""
    if VERSION < (5, 0, 0) or datablock.node_tree is None:
        datablock.use_nodes = True


def eevee_engine() -> str:
    return "BLENDER_EEVEE_NEXT" if (4, 2, 0) <= VERSION < (5, 0, 0) else "BLENDER_EEVEE"
