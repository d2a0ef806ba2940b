"""Per-object Mend settings: ``Object.mend`` (a PointerProperty, saved with the .blend).

``MendObjectSettings`` holds every parameter of detection, fill and display, plus the loops of
the last detection (a CollectionProperty of :class:`MendLoop`, shown in a UIList).

Which property feeds which keyword of the bpy-free API is the table :data:`API_OPTIONS`:
(property, keyword, function). The operators pass a keyword only when the API function
accepts it (see :func:`accepted_keywords`); the panels grey out the others.
"""

from __future__ import annotations

import inspect

import bpy
import numpy as np
from bpy.props import BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

HOLE_ID_ATTRIBUTE = "mend_hole_id"


# --------------------------------------------------------------------------- API defaults


def _api_default(function_name: str, keyword: str, fallback):
    """The API function's default for ``keyword`` (so a fresh object runs the API's defaults),
    or ``fallback`` when the function or the keyword is not there."""
    from . import api

    try:
        parameter = inspect.signature(getattr(api, function_name)).parameters[keyword]
    except (AttributeError, KeyError, TypeError, ValueError):
        return fallback
    default = parameter.default
    return fallback if default is inspect.Parameter.empty or type(default) is not type(fallback) else default


# --------------------------------------------------------------------------- loops


def _select_loop_points(settings, context):
    """UIList pick -> select the picked loop's points (vertex selection, object or edit mode)."""
    obj = settings.id_data
    index = settings.loops_index
    if not (0 <= index < len(settings.loops)) or obj.type != "MESH":
        return
    from . import bridge  # bpy module; imported here to keep registration order simple

    loop_id = settings.loops[index].loop_id
    mesh = obj.data
    if obj.mode == "EDIT":
        import bmesh

        bm = bmesh.from_edit_mesh(mesh)
        layer = bm.verts.layers.int.get(HOLE_ID_ATTRIBUTE)
        if layer is None:
            return
        for vert in bm.verts:
            vert.select_set(vert[layer] == loop_id)
        bm.select_flush_mode()
        bmesh.update_edit_mesh(mesh, loop_triangles=False, destructive=False)
        return
    attribute = mesh.attributes.get(HOLE_ID_ATTRIBUTE)
    if attribute is None or attribute.domain != "POINT" or attribute.data_type != "INT":
        return
    selected = bridge.read_attribute(attribute) == loop_id
    mesh.vertices.foreach_set("select", selected)
    if len(mesh.edges):
        ends = np.empty(len(mesh.edges) * 2, dtype=np.int32)
        mesh.edges.foreach_get("vertices", ends)
        mesh.edges.foreach_set("select", selected[ends.reshape(-1, 2)].all(axis=1))
    if len(mesh.polygons):
        mesh.polygons.foreach_set("select", np.zeros(len(mesh.polygons), dtype=bool))
    mesh.update()


class MendLoop(bpy.types.PropertyGroup):
    """One boundary loop of the last detection (read-only record, except ``fill``)."""

    loop_id: IntProperty(name="Id", description="Loop id (the value of mend_hole_id on its points)", default=-1)
    kind: EnumProperty(
        name="Kind",
        items=(("HOLE", "Hole", "A hole in the surface"), ("BORDER", "Border", "The outer border of an open scan")),
        default="HOLE",
    )
    points: IntProperty(name="Points", description="Points on the loop")
    perimeter: FloatProperty(name="Perimeter", description="Length of the loop (scene units)", subtype="DISTANCE")
    diameter: FloatProperty(name="Diameter", description="Largest distance between two loop points", subtype="DISTANCE")
    area: FloatProperty(name="Area", description="Area spanned by the loop (estimate of the missing area)")
    fill: BoolProperty(name="Fill", description="Fill this loop when Fill Holes runs with 'Checked loops'", default=True)


# --------------------------------------------------------------------------- settings


def _enum(*items):
    return tuple((key, name, text) for key, name, text in items)


class MendObjectSettings(bpy.types.PropertyGroup):
    """Mend parameters of one point-cloud object."""

    # -- normals (mend.compute_normals; also used by detection when the cloud has none)
    normal_k: IntProperty(
        name="Neighbours",
        description="Number of nearest neighbours fitted for each normal (mend.compute_normals k)",
        default=16, min=3, soft_max=64, max=512,
    )

    # -- detection
    threshold: FloatProperty(
        name="Threshold",
        description="Boundary probability from which a point is a boundary candidate. "
                    "Rim points score about 1, the row inside 0.5-0.7, interior points 0.1-0.35",
        default=_api_default("detect_holes", "threshold", 0.7), min=0.0, max=1.0, subtype="FACTOR",
    )
    boundary_k: IntProperty(
        name="Neighbours",
        description="Neighbours per point projected onto its tangent plane for the boundary criteria",
        default=_api_default("detect_holes", "k", 16), min=3, soft_max=40, max=256,
    )
    link_radius: FloatProperty(
        name="Link Radius",
        description="Boundary candidates closer than this (in point spacings) are linked into loops",
        default=_api_default("detect_holes", "link_radius", 3.5), min=0.5, soft_max=8.0, max=50.0,
    )
    min_points: IntProperty(
        name="Min Points", description="Loops with fewer points are noise and dropped", default=_api_default("detect_holes", "min_points", 10), min=0, soft_max=100,
    )
    min_perimeter: FloatProperty(
        name="Min Perimeter", description="Loops shorter than this (in point spacings) are dropped",
        default=_api_default("detect_holes", "min_perimeter", 8.0), min=0.0, soft_max=100.0,
    )
    gate_radius: FloatProperty(
        name="Gate Radius",
        description="Geodesic radius (spacings) of the gate that forces a loop to go around; more than the band width",
        default=6.0, min=1.0, soft_max=20.0, max=200.0,
    )
    peel_radius: FloatProperty(
        name="Peel Radius", description="Candidates within this distance (spacings) of a found loop leave the band",
        default=2.0, min=0.0, soft_max=10.0, max=100.0,
    )
    angle_weight: FloatProperty(
        name="Angle Weight", description="Weight of the angular-gap criterion (weights are normalised)",
        default=_api_default("detect_holes", "angle_weight", 0.5), min=0.0, max=1.0, subtype="FACTOR",
    )
    half_disc_weight: FloatProperty(
        name="Half-Disc Weight", description="Weight of the half-disc criterion (weights are normalised)",
        default=_api_default("detect_holes", "half_disc_weight", 0.3), min=0.0, max=1.0, subtype="FACTOR",
    )
    shape_weight: FloatProperty(
        name="Shape Weight", description="Weight of the neighbourhood-shape criterion (weights are normalised)",
        default=_api_default("detect_holes", "shape_weight", 0.2), min=0.0, max=1.0, subtype="FACTOR",
    )
    undecided_score: FloatProperty(
        name="Undecided Score",
        description="Loops whose hole/border side score is below this are classified by their size",
        default=0.2, min=0.0, max=1.0, subtype="FACTOR",
    )
    min_regularity: FloatProperty(
        name="Min Regularity",
        description="Below this sampling regularity (white-noise-like points, e.g. a random subsample) detection runs "
                    "on a blue-noise subset of the points; 0 turns that off",
        default=_api_default("detect_holes", "min_regularity", 0.7), min=0.0, max=2.0,
    )
    reverse_from: FloatProperty(
        name="Reverse From",
        description="Points with a boundary probability of at least this are measured again with their reverse "
                    "neighbours (points that have them among their nearest), which clears a density step's false "
                    "border; above 1 turns that off",
        default=_api_default("detect_holes", "reverse_from", 0.45), min=0.0, max=1.01, subtype="FACTOR",
    )
    exclusion_radius: FloatProperty(
        name="Exclusion Radius",
        description="Radius of the blue-noise subset's exclusion discs, in local density spacings",
        default=_api_default("detect_holes", "exclusion_radius", 1.0), min=0.05, soft_max=2.0, max=10.0,
    )

    # -- what the last detection found (written by mend.detect_holes)
    loops: CollectionProperty(type=MendLoop, name="Loops")
    loops_index: IntProperty(name="Active Loop", default=-1, update=_select_loop_points)
    detected_points: IntProperty(name="Detected Points", description="Point count at the last detection", default=0)
    spacing: FloatProperty(name="Spacing", description="Mean point spacing measured by the last detection", default=0.0)

    # -- fill: which holes
    hole_choice: EnumProperty(
        name="Holes",
        description="Which loops Fill Holes fills",
        items=_enum(
            ("CHECKED", "Checked Loops", "The loops ticked in the list of the last detection"),
            ("ALL", "All Holes", "Every detected hole within the diameter bounds (detection runs again)"),
        ),
        default="CHECKED",
    )
    min_diameter: FloatProperty(
        name="Min Diameter", description="Smaller loops are not filled (0: no bound)", default=0.0, min=0.0, subtype="DISTANCE",
    )
    max_diameter: FloatProperty(
        name="Max Diameter", description="Larger loops are not filled (0: no bound)", default=0.0, min=0.0, subtype="DISTANCE",
    )
    include_borders: BoolProperty(
        name="Include Borders", description="Also fill the outer borders of an open scan (with All Holes)", default=False,
    )

    # -- fill: how
    fill_mode: EnumProperty(
        name="Fill",
        items=_enum(
            ("DETAIL", "Detail", "Smooth patch, then surface detail copied from the scan (paper section 5)"),
            ("SMOOTH", "Smooth", "Smooth patch only (RBF surface resampled at the scan's density)"),
        ),
        default="DETAIL" if _api_default("fill_holes", "detail", False) else "SMOOTH",
    )
    detail_operator: EnumProperty(
        name="Operator",
        description="Operator that extracts the detail texture from the scan",
        items=_enum(
            ("trilateral", "Trilateral", "Feature-preserving trilateral filter residual (paper default)"),
            ("laplacian", "Laplacian", "Point minus its neighbourhood mean: faster, blurs features"),
        ),
        default="trilateral",
    )
    detail_on_every_point: BoolProperty(
        name="Detail Everywhere",
        description="Write the scan's detail texture on every point, for viewing (off: only around the filled "
                    "holes, 0 elsewhere); the points do not move",
        default=False,
    )
    seed: IntProperty(name="Seed", description="Seed of every random choice (same seed, same result)", default=0, min=0)
    attribute_k: IntProperty(
        name="Attribute Neighbours",
        description="New points take the mean float attributes of this many nearest input points "
                    "(integer attributes and colours: the nearest one)",
        default=4, min=1, max=64,
    )

    # -- fill: influence region
    alpha: FloatProperty(name="Alpha", description="Weight of the rim roughness in the influence offset R",
                         default=0.5, min=0.0, max=1.0, subtype="FACTOR")
    beta: FloatProperty(name="Beta", description="Weight of the rim curvature in the influence offset R",
                        default=0.5, min=0.0, max=1.0, subtype="FACTOR")
    base_offset: FloatProperty(name="Base Offset", description="R of a flat round hole, in spacings",
                               default=8.0, min=0.5, soft_max=20.0, max=100.0)
    roughness_gain: FloatProperty(name="Roughness Gain", description="How fast R grows with the rim's roughness",
                                  default=4.0, min=0.0, soft_max=20.0, max=100.0)
    min_offset: FloatProperty(name="Min Offset", description="Lower bound of R, in spacings",
                              default=3.0, min=0.5, soft_max=20.0, max=100.0)
    max_offset: FloatProperty(name="Max Offset", description="Upper bound of R, in spacings",
                              default=30.0, min=1.0, soft_max=50.0, max=500.0)
    graph_k: IntProperty(name="Graph Neighbours", description="Neighbours per point of the graph the region grows along",
                         default=10, min=3, soft_max=32, max=128)
    max_edge: FloatProperty(name="Max Edge", description="Graph edges longer than this (spacings) are not followed",
                            default=3.0, min=0.5, soft_max=10.0, max=100.0)
    min_normal_cos: FloatProperty(name="Min Normal Cosine",
                                  description="Graph edges between points whose normals agree less are not followed",
                                  default=0.3, min=-1.0, max=1.0)
    min_rim_normal_cos: FloatProperty(name="Min Rim Normal Cosine",
                                      description="Points whose normal agrees less with the rim's mean normal are "
                                                  "left out of the region (the far side of a thin part)",
                                      default=0.0, min=-1.0, max=1.0)
    one_sided_rim: FloatProperty(name="One-Sided Rim",
                                 description="A rim whose mean normal is shorter than this faces several ways (a cut "
                                             "across a thin tip): points are then tested against the rim point "
                                             "they were reached from",
                                 default=0.5, min=0.0, max=1.0)

    # -- fill: RBF
    finest_support: FloatProperty(name="Finest Support", description="Support radius of the finest RBF level, in spacings",
                                  default=6.0, min=1.0, soft_max=20.0, max=200.0)
    coarsest_support: FloatProperty(name="Coarsest Support",
                                    description="Support of the coarsest level, times the region's bounding-box diagonal",
                                    default=0.75, min=0.05, max=4.0)
    cells_per_support: FloatProperty(name="Cells per Support", description="Centres across one support radius per level",
                                     default=3.0, min=1.0, soft_max=8.0, max=20.0)
    min_quadric_points: IntProperty(name="Min Quadric Points",
                                    description="Fewer points in a centre's support: its local function is the tangent plane",
                                    default=10, min=3, max=200)
    fit_support: FloatProperty(name="Fit Support",
                               description="Each centre's quadric is fitted to the points within this fraction of its support",
                               default=1.0, min=0.05, max=2.0)
    sheet_normal_cos: FloatProperty(name="Sheet Normal Cosine",
                                    description="Points whose normal agrees less with a centre's normal are another "
                                                "sheet and stay out of its quadric",
                                    default=0.0, min=-1.0, max=1.0)
    tangent_terms: BoolProperty(name="Tangent Terms",
                                description="Local quadrics also get linear and constant terms (absorbs the tilt of "
                                            "normals on bumpy detail)",
                                default=True)
    region_quadric: BoolProperty(name="Region Quadric",
                                 description="The coarsest level uses one quadric of the whole influence region "
                                             "(the hole-scale shape, with the rim's detail averaged out)",
                                 default=True)
    average_normals: BoolProperty(name="Average Normals",
                                  description="Each quadric's frame normal is the mean normal within its fit radius",
                                  default=False)
    parallel_holes: BoolProperty(name="Parallel Holes", description="Fill holes on several threads (same result)",
                                 default=True)
    regularization: FloatProperty(name="Regularization",
                                  description="Added to each level's system diagonal: 0 interpolates the points "
                                              "exactly, more smooths over the rim's bumps",
                                  default=1e-9, min=0.0, max=1.0, precision=9)
    coarse_regularization: FloatProperty(name="Coarse Regularization",
                                         description="Added to the regularization of every RBF level but the finest, "
                                                     "for every hole (on top of Shape Regularization's own)",
                                         default=0.0, min=0.0, max=100.0)
    shape_regularization: FloatProperty(name="Shape Regularization",
                                        description="Where the ring round a hole is a quadric plus relief, the coarser "
                                                    "RBF levels approximate with up to this regularization, so the "
                                                    "patch does not carry the rim's bumps into the hole (0: off)",
                                        default=0.3, min=0.0, max=100.0)
    shape_ratio_limit: FloatProperty(name="Shape Ratio Limit",
                                     description="Ring residual to one quadric over its residual to local quadrics "
                                                 "at which Shape Regularization has faded to 0 (at 1 it is full)",
                                     default=3.0, min=1.0, max=1000.0)
    shape_window: FloatProperty(name="Shape Window",
                                description="Window of the local quadrics of Shape Regularization, in spacings",
                                default=5.0, min=1.0, max=100.0)
    max_levels: IntProperty(name="Max Levels", description="Upper bound on the number of RBF levels",
                            default=12, min=1, max=24)

    # -- fill: resampling
    voxel_size: FloatProperty(name="Voxel Size", description="Voxel edge of the resampling grid, in spacings",
                              default=0.5, min=0.05, soft_max=2.0, max=5.0)
    band_voxels: FloatProperty(name="Band Voxels", description="Narrow-band half width, in voxels",
                               default=2.0, min=0.5, max=10.0)
    min_input_distance: FloatProperty(name="Min Input Distance",
                                      description="Samples closer than this (spacings) to an input point are dropped",
                                      default=0.7, min=0.0, max=5.0)
    density_radius: FloatProperty(name="Density Radius",
                                  description="Radius (spacings) over which the input density near the rim is counted",
                                  default=4.0, min=0.5, max=50.0)
    disk_packing: FloatProperty(name="Disk Packing",
                                description="Poisson-disk packing: 0.55 reproduces the input's point count per area",
                                default=0.55, min=0.1, max=2.0)
    hover_cos: FloatProperty(name="Hover Cosine",
                             description="Samples whose offset from the nearest input point runs closer than this "
                                         "cosine to its normal hover over existing surface and are dropped (above 1: off)",
                             default=0.9, min=0.0, max=2.0)
    weak_gradient: FloatProperty(name="Weak Gradient",
                                 description="Zero crossings where the implicit's gradient is below this fraction of "
                                             "its median at the rim are dropped (phantom sheets far from the data)",
                                 default=0.05, min=0.0, max=1.0)

    # -- fill: detail synthesis
    detail_k: IntProperty(name="Detail Neighbours", description="Neighbours of the detail-texture operator",
                          default=16, min=3, soft_max=64, max=256)
    curvature_k: IntProperty(name="Curvature Neighbours", description="Neighbours of the curvature estimate",
                             default=16, min=3, soft_max=64, max=256)
    base_k: IntProperty(name="Base Neighbours", description="Neighbours of the smooth base surface of the relief",
                        default=160, min=8, soft_max=512, max=4096)
    compensate_curvature: BoolProperty(name="Compensate Curvature",
                                       description="Remove the curvature's share from the detail texture", default=True)
    cluster_scale: FloatProperty(name="Cluster Scale", description="Size of the patching units, in spacings",
                                 default=2.0, min=0.5, max=20.0)
    overlap_scale: FloatProperty(name="Overlap Scale", description="Overlap of neighbouring patching units",
                                 default=1.0, min=0.0, max=5.0)
    coarse_cluster_scale: FloatProperty(name="Coarse Cluster Scale",
                                        description="Coarse-to-fine: size (spacings) of the patching units of a first "
                                                    "synthesis that starts the one with Cluster Scale (0: one pass)",
                                        default=5.0, min=0.0, max=20.0)
    coarse_iterations: IntProperty(name="Coarse Iterations",
                                   description="Iteration cap of the coarse pass (-1: as Max Iterations)",
                                   default=-1, min=-1, soft_max=100, max=1000)
    coarse_source_grids: IntProperty(name="Coarse Source Grids",
                                     description="Coarse-to-fine: source grids of the coarse pass (at most)",
                                     default=1500, min=1, soft_max=20000, max=1000000)
    initial_weight: FloatProperty(name="Initial Weight",
                                  description="Coarse-to-fine: pull of the fine synthesis to the coarse result",
                                  default=0.0, min=0.0, soft_max=20.0, max=1000.0)
    grid_resolution: IntProperty(name="Grid Resolution", description="Nodes per side of each texture grid (odd)",
                                 default=7, min=3, max=21, step=2)
    node_neighbors: IntProperty(name="Node Neighbours", description="Points averaged into each grid node",
                                default=9, min=1, max=64)
    constraint_weight: FloatProperty(name="Constraint Weight",
                                     description="Weight of the known points around the hole in the synthesis energy",
                                     default=4.0, min=0.0, soft_max=20.0, max=1000.0)
    robust: BoolProperty(name="Robust", description="Robust (reweighted) texture optimisation", default=True)
    robust_exponent: FloatProperty(name="Robust Exponent", description="Exponent of the robust norm",
                                   default=0.8, min=0.1, max=2.0)
    max_iterations: IntProperty(name="Max Iterations", description="Texture optimisation iterations",
                                default=30, min=1, soft_max=100, max=1000)
    candidates: IntProperty(name="Candidates", description="Source candidates tried per patching unit",
                            default=8, min=1, max=64)
    displacement: EnumProperty(
        name="Displacement",
        items=_enum(
            ("relief", "Relief", "Move by the synthesized relief height (keeps the source's amplitude)"),
            ("integrated_detail", "Integrated Detail",
             "Move so that the patch's detail texture becomes the synthesized one (flatter than Relief)"),
            ("detail_texture", "Detail Texture", "Move by the detail texture itself (the paper's p' = p + c n)"),
        ),
        default="relief",
    )
    max_source_grids: IntProperty(name="Max Source Grids",
                                  description="Source grids are taken among this many input points nearest the hole",
                                  default=6000, min=16, max=10_000_000)
    bound_amplitude: BoolProperty(name="Bound Amplitude",
                                  description="Make the fill no rougher than the surface around the hole "
                                              "(see Max Amplitude Gain)", default=True)
    max_amplitude_gain: FloatProperty(name="Max Amplitude Gain",
                                      description="Bound Amplitude also raises a fill calmer than the surface around "
                                                  "the hole, by at most this factor (1: only ever scaled down)",
                                      default=1.0, min=1.0, max=10.0)
    consistent_frames: BoolProperty(name="Consistent Frames",
                                    description="Orient every texture grid of a hole along one direction, so that "
                                                "copies land in the scan's orientation and continue its relief in phase "
                                                "(off: each grid's own principal axes)",
                                    default=True)
    rotations: IntProperty(name="Rotations",
                           description="In-plane turns of every source grid tried by the matching: 1, 2 (as built and "
                                       "turned 180 degrees) or 4 (also the quarter turns)",
                           default=2, min=1, max=4)
    rim_correction: BoolProperty(name="Rim Correction",
                                 description="Blend the fill's relief into the rim's over the first patching unit, "
                                             "so the fill meets the scan without a step", default=True)
    measure_rim_height: BoolProperty(name="Measure Rim Height",
                                     description="Rim correction: measure how far the rim lies off the smooth patch "
                                                 "(off: take 0, since the smooth patch passes through the rim; the "
                                                 "measure is noisier than that patch's own error there)",
                                     default=False)
    detail_normals: BoolProperty(name="Detail Normals",
                                 description="Re-estimate the normals of the displaced points from their "
                                             "neighbourhood (off: keep the smooth patch's normal)",
                                 default=True)
    relief_on_patch: BoolProperty(name="Relief on Patch",
                                  description="Measure the rim's and the patch's relief on the input joined with the "
                                              "patch, and move each new point by the copied relief minus the patch's own",
                                  default=True)
    rim_taper: FloatProperty(name="Rim Taper",
                             description="The displacement fades in from the input over this many patching-unit "
                                         "radii (0: no fade)",
                             default=1.0, min=0.0, max=10.0)
    match_on_relief: BoolProperty(name="Match on Relief",
                                  description="Match grids on the relief height instead of the operator's detail texture",
                                  default=False)
    propagate_initialization: BoolProperty(name="Propagate Initialization",
                                           description="Start inner units from the matches of their neighbours "
                                                       "(rim inwards) instead of random sources",
                                           default=False)
    histogram_matching: BoolProperty(name="Histogram Matching",
                                     description="Match the synthesized texture's histogram to the sources'",
                                     default=True)
    histogram_feather: FloatProperty(name="Histogram Feather",
                                     description="Histogram matching fades in from the rim over this many "
                                                 "patching-unit radii (0: matched up to the rim)",
                                     default=1.0, min=0.0, max=10.0)
    histogram_feather_depth: FloatProperty(name="Histogram Feather Depth",
                                           description="The histogram matching's fade from the rim is at most this "
                                                       "fraction of the hole's depth, so small holes are not left "
                                                       "calmer than their surroundings (small values match nearly "
                                                       "up to the rim; exactly 0 turns the cap off)",
                                           default=0.5, min=0.0, max=1.0)

    # -- display
    display_mode: EnumProperty(
        name="Colour By",
        items=_enum(
            ("DETAIL", "Detail", "Detail texture (mend_detail), diverging blue-white-red"),
            ("PROBABILITY", "Boundary Probability", "mend_boundary_probability, 0 to 1"),
            ("FILLED", "Filled", "New points (mend_filled = 1) against the original ones"),
        ),
        default="DETAIL",
    )
    point_radius: FloatProperty(
        name="Point Radius", description="Radius of the displayed points (0: half the detected spacing)",
        default=0.0, min=0.0, subtype="DISTANCE",
    )
    last_report: StringProperty(name="Last Run", description="What the last Mend operator did", default="")


# --------------------------------------------------------------------------- API keywords

DETECT = "detect_holes"
FILL = "fill_holes"

#: (property, API keyword, functions that take it). The property group above is the UI; this
#: table is the wiring; the operators filter it by what the installed API accepts.
API_OPTIONS = (
    ("threshold", "threshold", (DETECT, FILL)),
    ("boundary_k", "k", (DETECT, FILL)),
    ("link_radius", "link_radius", (DETECT, FILL)),
    ("min_points", "min_points", (DETECT, FILL)),
    ("min_perimeter", "min_perimeter", (DETECT, FILL)),
    ("gate_radius", "gate_radius", (DETECT, FILL)),
    ("peel_radius", "peel_radius", (DETECT, FILL)),
    ("angle_weight", "angle_weight", (DETECT, FILL)),
    ("half_disc_weight", "half_disc_weight", (DETECT, FILL)),
    ("shape_weight", "shape_weight", (DETECT, FILL)),
    ("undecided_score", "undecided_score", (DETECT, FILL)),
    ("normal_k", "normal_k", (DETECT, FILL)),
    ("min_regularity", "min_regularity", (DETECT, FILL)),
    ("exclusion_radius", "exclusion_radius", (DETECT, FILL)),
    ("reverse_from", "reverse_from", (DETECT, FILL)),
    ("detail_operator", "operator", (FILL,)),
    ("detail_on_every_point", "detail_on_every_point", (FILL,)),
    ("attribute_k", "attribute_k", (FILL,)),
    ("alpha", "alpha", (FILL,)),
    ("beta", "beta", (FILL,)),
    ("base_offset", "base_offset", (FILL,)),
    ("roughness_gain", "roughness_gain", (FILL,)),
    ("min_offset", "min_offset", (FILL,)),
    ("max_offset", "max_offset", (FILL,)),
    ("graph_k", "graph_k", (FILL,)),
    ("max_edge", "max_edge", (FILL,)),
    ("min_normal_cos", "min_normal_cos", (FILL,)),
    ("min_rim_normal_cos", "min_rim_normal_cos", (FILL,)),
    ("one_sided_rim", "one_sided_rim", (FILL,)),
    ("finest_support", "finest_support", (FILL,)),
    ("coarsest_support", "coarsest_support", (FILL,)),
    ("cells_per_support", "cells_per_support", (FILL,)),
    ("min_quadric_points", "min_quadric_points", (FILL,)),
    ("fit_support", "fit_support", (FILL,)),
    ("sheet_normal_cos", "sheet_normal_cos", (FILL,)),
    ("tangent_terms", "tangent_terms", (FILL,)),
    ("region_quadric", "region_quadric", (FILL,)),
    ("average_normals", "average_normals", (FILL,)),
    ("parallel_holes", "parallel_holes", (FILL,)),
    ("regularization", "regularization", (FILL,)),
    ("coarse_regularization", "coarse_regularization", (FILL,)),
    ("shape_regularization", "shape_regularization", (FILL,)),
    ("shape_ratio_limit", "shape_ratio_limit", (FILL,)),
    ("shape_window", "shape_window", (FILL,)),
    ("max_levels", "max_levels", (FILL,)),
    ("voxel_size", "voxel_size", (FILL,)),
    ("band_voxels", "band_voxels", (FILL,)),
    ("min_input_distance", "min_input_distance", (FILL,)),
    ("density_radius", "density_radius", (FILL,)),
    ("disk_packing", "disk_packing", (FILL,)),
    ("weak_gradient", "weak_gradient", (FILL,)),
    ("hover_cos", "hover_cos", (FILL,)),
    ("detail_k", "detail_k", (FILL,)),
    ("curvature_k", "curvature_k", (FILL,)),
    ("base_k", "base_k", (FILL,)),
    ("compensate_curvature", "compensate_curvature", (FILL,)),
    ("cluster_scale", "cluster_scale", (FILL,)),
    ("overlap_scale", "overlap_scale", (FILL,)),
    ("coarse_cluster_scale", "coarse_cluster_scale", (FILL,)),
    ("coarse_iterations", "coarse_iterations", (FILL,)),
    ("coarse_source_grids", "coarse_source_grids", (FILL,)),
    ("initial_weight", "initial_weight", (FILL,)),
    ("grid_resolution", "grid_resolution", (FILL,)),
    ("node_neighbors", "node_neighbors", (FILL,)),
    ("constraint_weight", "constraint_weight", (FILL,)),
    ("robust", "robust", (FILL,)),
    ("robust_exponent", "robust_exponent", (FILL,)),
    ("max_iterations", "detail_iterations", (FILL,)),
    ("candidates", "candidates", (FILL,)),
    ("displacement", "displacement", (FILL,)),
    ("max_source_grids", "max_source_grids", (FILL,)),
    ("bound_amplitude", "bound_amplitude", (FILL,)),
    ("max_amplitude_gain", "max_amplitude_gain", (FILL,)),
    ("consistent_frames", "consistent_frames", (FILL,)),
    ("rotations", "rotations", (FILL,)),
    ("rim_correction", "rim_correction", (FILL,)),
    ("measure_rim_height", "measure_rim_height", (FILL,)),
    ("detail_normals", "detail_normals", (FILL,)),
    ("relief_on_patch", "relief_on_patch", (FILL,)),
    ("rim_taper", "rim_taper", (FILL,)),
    ("match_on_relief", "match_on_relief", (FILL,)),
    ("propagate_initialization", "propagate_initialization", (FILL,)),
    ("histogram_matching", "histogram_matching", (FILL,)),
    ("histogram_feather", "histogram_feather", (FILL,)),
    ("histogram_feather_depth", "histogram_feather_depth", (FILL,)),
)

#: Stage options of API functions that take **kwargs without publishing a <NAME>_OPTIONS list
#: (mend.api.fill publishes FILL_HOLES_OPTIONS, so none is needed today).
_KNOWN_STAGE_OPTIONS: dict = {}

_ACCEPTED: dict = {}


def accepted_keywords(function_name: str):
    """Keywords the API function takes (a frozenset), or None when it takes any (**kwargs)
    and publishes no list. An API module may publish its list as ``<FUNCTION>_OPTIONS``."""
    from . import api

    function = getattr(api, function_name, None)
    key = (function_name, id(function))
    if key in _ACCEPTED:
        return _ACCEPTED[key]
    result: frozenset | None = frozenset()
    if function is not None:
        published = getattr(api, function_name.upper() + "_OPTIONS", None)
        try:
            parameters = inspect.signature(function).parameters.values()
        except (TypeError, ValueError):
            parameters = ()
        names = {p.name for p in parameters if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)}
        if published is not None:
            names |= set(published)
        elif any(p.kind == p.VAR_KEYWORD for p in parameters):
            known = _KNOWN_STAGE_OPTIONS.get(function_name)
            names = None if known is None else names | known
        result = None if names is None else frozenset(names)
    _ACCEPTED[key] = result
    return result


def is_accepted(prop: str, function_name: str) -> bool:
    accepted = accepted_keywords(function_name)
    for name, keyword, functions in API_OPTIONS:
        if name == prop:
            return function_name in functions and (accepted is None or keyword in accepted)
    return False


def api_keywords(settings, function_name: str) -> dict:
    """Keyword arguments of ``function_name`` from the settings (only those it accepts).

    Detection parameters are always passed (fill_holes detects again and must number the loops
    as detect_holes did). Other stage options are passed only when they differ from the
    property's default (the defaults are the native ones), so the native defaults rule.
    """
    accepted = accepted_keywords(function_name)
    rna = settings.bl_rna.properties
    keywords = {}
    for prop, keyword, functions in API_OPTIONS:
        if function_name not in functions or (accepted is not None and keyword not in accepted):
            continue
        value = getattr(settings, prop)
        if DETECT not in functions or accepted is None:
            default = rna[prop].default
            if value == default or (isinstance(value, float) and abs(value - default) <= 1e-6 * max(1.0, abs(default))):
                continue
        keywords[keyword] = value
    return keywords


def detection_mismatch(settings) -> list:
    """Detection parameters set away from their defaults that fill_holes cannot take: its own
    detection would then differ from the one shown (names of those properties)."""
    rna = settings.bl_rna.properties
    return [prop for prop, _, functions in API_OPTIONS
            if DETECT in functions and is_accepted(prop, DETECT) and not is_accepted(prop, FILL)
            and abs(getattr(settings, prop) - rna[prop].default) > 1e-6]


CLASSES = (MendLoop, MendObjectSettings)
