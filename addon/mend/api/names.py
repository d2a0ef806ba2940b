"""Point attribute names shared by the CLI (``mend detect`` / ``mend fill``), the API and the
Blender add-on: a file written by one is read by the others under the same names.

========================  ======  ================================================================
name                      type    meaning
========================  ======  ================================================================
``boundary_probability``  float   probability that the point lies on a hole's rim, 0..1 (detect)
``hole_id``               int     loop id on loop points, the filled hole's id on new points, else -1
``filled``                uchar   1 on points added by the fill, 0 on input points
``detail``                float   detail texture, scene units along the normal (fill)
========================  ======  ================================================================

Normals are the PLY columns nx ny nz; in Blender they are the point attribute ``normal`` where
the version allows that name, else ``mend_normal`` (see ``mend.compat``).
"""

BOUNDARY_PROBABILITY = "boundary_probability"
HOLE_ID = "hole_id"
FILLED = "filled"
DETAIL = "detail"

#: Everything detect and fill write, in that order.
OUTPUTS = (BOUNDARY_PROBABILITY, HOLE_ID, FILLED, DETAIL)
