"""Detect / fill / display operators inside Blender, against the bpy-free API.

The cloud is a unit sphere (Fibonacci sampling, ~6,000 points, radial normals) with the cap
z > 0.8 cut out: one hole, no border. Operators are called through bpy.ops; in background mode
they run synchronously (execute), which is the modal path minus the timer (the modal driver is
tested on its own with a fake window manager).
"""

import time

import bpy
import numpy as np
import pytest

import mend
from mend import bridge, compat, display, jobs, operators, panels, properties

from clouds import sphere_with_cap_cut  # noqa: F401  (also used by other test modules)

FILL_ATTRIBUTES = ("filled", "hole_id", bridge.NORMAL_ATTRIBUTE)


def make_cloud_object(name="scan", with_colour=True):
    positions, normals = sphere_with_cap_cut()
    count = len(positions)
    attributes = {}
    if with_colour:
        attributes = {
            "red": np.clip(128 + 120 * positions[:, 0], 0, 255).astype(np.uint8),
            "green": np.clip(128 + 120 * positions[:, 1], 0, 255).astype(np.uint8),
            "blue": np.full(count, 200, np.uint8),
            "intensity": (positions[:, 2] + 2).astype(np.float32),
        }
    cloud = mend.PointCloud(positions=positions, normals=normals, attributes=attributes)
    obj = bridge.object_from_cloud(cloud, name=name)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    return obj


def snapshot(obj) -> dict:
    """Everything about the mesh data a run could change."""
    mesh = obj.data
    state = {"count": len(mesh.vertices), "positions": bridge.get_positions(obj).tobytes(),
             "loops": len(obj.mend.loops), "modifiers": [m.name for m in obj.modifiers]}
    for attribute in mesh.attributes:
        if attribute.data_type in bridge._ACCESS:
            state["attr:" + attribute.name] = (attribute.domain, attribute.data_type, bridge.read_attribute(attribute).tobytes())
    return state


def values(obj, name):
    return bridge.read_attribute(obj.data.attributes[name])


def detect_keywords(obj):
    return properties.api_keywords(obj.mend, "detect")


# --------------------------------------------------------------------------- detect


def test_detect_operator_matches_api():
    obj = make_cloud_object()
    positions, normals = bridge.get_positions(obj), bridge.get_normals(obj)
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    expected = mend.detect_holes(positions, normals, **detect_keywords(obj))
    assert np.array_equal(values(obj, "boundary_probability"), expected.boundary_probability)
    assert np.array_equal(values(obj, "hole_id"), expected.hole_id)
    loops = obj.mend.loops
    assert len(loops) == len(expected.loops) >= 1
    for record, loop in zip(loops, expected.loops):
        assert record.loop_id == loop.id and record.points == len(loop.points)
        assert record.kind == ("BORDER" if loop.kind == "border" else "HOLE")
        assert record.diameter == pytest.approx(loop.diameter, rel=1e-6)
    hole = next(record for record in loops if record.kind == "HOLE")
    # the cap z > 0.8 of a unit sphere: rim radius 0.6, diameter about 1.2
    assert 1.0 < hole.diameter < 1.4
    assert obj.mend.detected_points == len(positions)
    assert "hole(s)" in obj.mend.last_report


def test_detect_reports_a_blue_noise_subset_on_white_noise():
    rng = np.random.default_rng(3)
    points = np.column_stack([rng.uniform(0, 2, 5000), rng.uniform(0, 2, 5000), np.zeros(5000)])
    points = np.ascontiguousarray(points[np.linalg.norm(points[:, :2] - 1.0, axis=1) > 0.3], dtype=np.float32)
    cloud = mend.PointCloud(positions=points, normals=np.tile(np.float32([0, 0, 1]), (len(points), 1)))
    obj = bridge.object_from_cloud(cloud, name="white noise")
    bpy.context.view_layer.objects.active = obj
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    assert "blue-noise subset" in obj.mend.last_report
    assert sorted(record.kind for record in obj.mend.loops) == ["BORDER", "HOLE"]
    assert len(values(obj, "boundary_probability")) == len(points)  # every point gets one
    obj.mend.min_regularity = 0.0  # the panel's switch: every point, and the gaps pass for holes
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    assert "blue-noise subset" not in obj.mend.last_report
    assert len(obj.mend.loops) > 2  # measured: 5 (4 "borders" in the gaps)


def test_reports_say_the_closure_and_what_was_left_open():
    # an open sheet (a jittered grid) with a round hole: its outer loop is the border, which a
    # fill of every hole leaves open and names, with the option that would fill it
    rng = np.random.default_rng(5)
    g = np.arange(60, dtype=np.float32) / 30.0
    x, y = np.meshgrid(g, g)
    points = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)]).astype(np.float32)
    points[:, :2] += rng.uniform(-0.005, 0.005, (len(points), 2)).astype(np.float32)
    points = np.ascontiguousarray(points[np.linalg.norm(points[:, :2] - 1.0, axis=1) > 0.3])
    cloud = mend.PointCloud(positions=points, normals=np.tile(np.float32([0, 0, 1]), (len(points), 1)))
    obj = bridge.object_from_cloud(cloud, name="sheet with a hole")
    bpy.context.view_layer.objects.active = obj
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    assert "closure 0.00" in obj.mend.last_report and "open surface" in obj.mend.last_report
    assert sorted(record.kind for record in obj.mend.loops) == ["BORDER", "HOLE"]
    obj.mend.hole_choice = "ALL"
    obj.mend.detail = False
    assert bpy.ops.mend.fill_holes() == {"FINISHED"}
    target = bpy.context.view_layer.objects.active
    assert "1 loop(s) left open" in target.mend.last_report, target.mend.last_report


def test_picking_a_loop_selects_its_points():
    obj = make_cloud_object()
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    obj.mend.loops_index = 0
    selected = np.empty(len(obj.data.vertices), dtype=bool)
    obj.data.vertices.foreach_get("select", selected)
    assert np.array_equal(selected, values(obj, "hole_id") == obj.mend.loops[0].loop_id)
    assert selected.sum() == obj.mend.loops[0].points
    assert bpy.ops.mend.select_loop(index=0) == {"FINISHED"}


# --------------------------------------------------------------------------- fill


def _api_fill(obj, inputs, holes):
    keywords = properties.api_keywords(obj.mend, "fill")
    detection = mend.detect_holes(inputs.positions, inputs.normals, **detect_keywords(obj))
    return mend.fill_holes(inputs.positions, inputs.normals, dict(inputs.attributes), holes=holes, detection=detection,
                           **keywords)


@pytest.mark.parametrize("mode", ["SMOOTH", "DETAIL", "DETAIL_EVERYWHERE"])
def test_fill_operator_matches_api_and_extends_attributes(mode):
    obj = make_cloud_object()
    everywhere = mode == "DETAIL_EVERYWHERE"
    mode = "DETAIL" if everywhere else mode
    obj.mend.detail = mode == "DETAIL"
    obj.mend.detail_on_every_point = everywhere
    obj.mend.seed = 3
    count = len(obj.data.vertices)
    before = snapshot(obj)
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    holes = [record.loop_id for record in obj.mend.loops if record.fill]
    inputs = operators.Inputs(obj, with_attributes=True)
    result = _api_fill(obj, inputs, holes)
    assert bpy.ops.mend.fill_holes() == {"FINISHED"}
    total = len(obj.data.vertices)
    added = total - count
    assert added > 0 and total == len(result.positions)
    positions = bridge.get_positions(obj)
    assert positions.tobytes() == np.ascontiguousarray(result.positions, np.float32).tobytes()
    assert positions[:count].tobytes() == before["positions"]
    filled = values(obj, "filled")
    assert np.array_equal(filled, np.asarray(result.filled).astype(np.int32))
    assert filled[:count].sum() == 0 and filled[count:].all()
    assert np.array_equal(values(obj, "hole_id"), result.hole_id)
    assert np.array_equal(values(obj, bridge.NORMAL_ATTRIBUTE), result.normals)
    assert np.array_equal(values(obj, "detail"), result.detail)
    if everywhere:  # the scan's detail texture on every input row
        assert np.mean(values(obj, "detail")[:count] != 0) > 0.99
    # new points are in the cap hole
    assert positions[count:, 2].min() > 0.6
    # existing attributes kept on the input rows, extended from the surroundings on new rows
    for name in ("red", "green", "blue", "intensity", bridge.DISPLAY_COLOR_ATTRIBUTE):
        stored = values(obj, name)
        original = np.frombuffer(before["attr:" + name][2], dtype=stored.dtype).reshape((count, *stored.shape[1:]))
        assert np.array_equal(stored[:count], original), name
        assert len(stored) == total
    colour = values(obj, bridge.DISPLAY_COLOR_ATTRIBUTE)[count:]
    assert colour[:, 3].min() == 255 and colour[:, 2].min() == 200  # from the neighbours, not zeros
    intensity = values(obj, "intensity")[count:]
    assert intensity.min() > 2.5  # near the cap (z ~ 0.8 + 2), not 0
    for name in inputs.attributes:  # every attribute extended by the library's one rule
        assert np.array_equal(values(obj, name), np.asarray(result.attributes[name]).astype(values(obj, name).dtype)), name
    assert obj.mend.detected_points == 0 and len(obj.mend.loops) == 0  # detection is stale now
    assert "points added" in obj.mend.last_report


def test_fill_all_holes_without_detection():
    obj = make_cloud_object(with_colour=False)
    obj.mend.hole_choice = "ALL"
    obj.mend.detail = False
    count = len(obj.data.vertices)
    assert bpy.ops.mend.fill_holes() == {"FINISHED"}
    assert len(obj.data.vertices) > count


def test_fill_checked_needs_a_current_detection():
    obj = make_cloud_object()
    before = snapshot(obj)
    with pytest.raises(RuntimeError, match="Detect Holes first"):
        bpy.ops.mend.fill_holes()
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    for record in obj.mend.loops:
        record.fill = False
    with pytest.raises(RuntimeError, match="No loop is checked"):
        bpy.ops.mend.fill_holes()
    assert snapshot(obj)["positions"] == before["positions"]


def test_fill_checked_uses_the_detection_that_was_shown(monkeypatch):
    # Detect Holes keeps its detection: Fill Holes fills those loops without detecting again,
    # even when a detection option was changed since (the loops shown are what is filled).
    obj = make_cloud_object()
    obj.mend.detail = False
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    shown = values(obj, "hole_id")
    obj.mend.threshold = 0.9
    calls = []
    original = mend.api.detect_holes
    monkeypatch.setattr(mend.api, "detect_holes", lambda *args, **kwargs: calls.append(1) or original(*args, **kwargs))
    count = len(obj.data.vertices)
    assert bpy.ops.mend.fill_holes() == {"FINISHED"}
    assert calls == [] and len(obj.data.vertices) > count
    assert np.array_equal(values(obj, "hole_id")[:count], shown)


def test_fill_checked_after_a_reload_detects_again_and_checks_the_loops():
    # The detection is not saved with the .blend: after a reload Fill Holes detects again, and
    # refuses when the detection options no longer give the loops shown.
    obj = make_cloud_object()
    obj.mend.detail = False
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    operators._DETECTIONS.clear()  # what a reload leaves
    obj.mend.threshold = 0.95
    with pytest.raises(RuntimeError, match="detect again"):
        bpy.ops.mend.fill_holes()
    obj.mend.threshold = mend.OPTIONS["threshold"].default
    count = len(obj.data.vertices)
    assert bpy.ops.mend.fill_holes() == {"FINISHED"}
    assert len(obj.data.vertices) > count


# --------------------------------------------------------------------------- cancel, failure, undo


def _cancelled_progress():
    progress = mend.Progress()
    progress.cancel()
    return progress


@pytest.mark.parametrize("operator", ["detect_holes", "fill_holes"])
def test_cancelled_run_changes_nothing(monkeypatch, operator):
    obj = make_cloud_object()
    obj.mend.hole_choice = "ALL"
    obj.mend.detail = False
    before = snapshot(obj)
    monkeypatch.setattr(jobs, "new_progress", _cancelled_progress)
    assert getattr(bpy.ops.mend, operator)() == {"CANCELLED"}
    assert snapshot(obj) == before


def test_failed_fill_changes_nothing(monkeypatch):
    obj = make_cloud_object()
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    before = snapshot(obj)

    def broken(positions, *args, **kwargs):
        raise mend.InputError("synthetic failure")

    monkeypatch.setattr(mend.api, "fill_holes", broken)
    with pytest.raises(RuntimeError, match="synthetic failure"):
        bpy.ops.mend.fill_holes()
    assert snapshot(obj) == before

    class Garbage:  # a result with the wrong shapes: refused before anything is written
        positions = np.zeros((3, 3), np.float32)
        normals = filled = hole_id = None
        attributes, holes = {}, []

    monkeypatch.setattr(mend.api, "fill_holes", lambda *args, **kwargs: Garbage())
    with pytest.raises(RuntimeError, match="Fill failed"):
        bpy.ops.mend.fill_holes()
    assert snapshot(obj) == before


def test_undo_restores_the_object():
    """ed.undo works in background mode. bpy.ops calls push an undo step only when asked (the
    third positional argument, undo=True); a click in the UI always does for UNDO operators."""
    obj = make_cloud_object()
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    bpy.ops.ed.undo_push(message="before fill")
    before = snapshot(obj)
    assert bpy.ops.mend.fill_holes("EXEC_DEFAULT", True) == {"FINISHED"}
    assert len(bpy.data.objects["scan"].data.vertices) > before["count"]
    bpy.ops.ed.undo()
    assert snapshot(bpy.data.objects["scan"]) == before


def test_operators_are_undoable():
    for cls in operators.CLASSES:
        assert {"REGISTER", "UNDO"} <= cls.bl_options, cls.__name__


# --------------------------------------------------------------------------- modal machinery


class FakeWindowManager:
    def __init__(self):
        self.calls = []
        self.timers = []

    def progress_begin(self, low, high):
        self.calls.append(("begin", low, high))

    def progress_update(self, value):
        self.calls.append(("update", value))

    def progress_end(self):
        self.calls.append(("end",))

    def event_timer_add(self, interval, window=None):
        self.timers.append(object())
        return self.timers[-1]

    def event_timer_remove(self, timer):
        self.timers.remove(timer)


def _drive(driver, cancel_after=None, limit=60.0):
    started, events = time.perf_counter(), 0
    while time.perf_counter() - started < limit:
        event = "ESC" if cancel_after is not None and events == cancel_after else "TIMER"
        state = driver.step(event)
        events += 1
        if state != "RUNNING":
            return state
        time.sleep(0.005)
    raise AssertionError("the job did not end")


def test_modal_driver_runs_job_on_worker_thread_with_progress_bar():
    positions, _ = sphere_with_cap_cut(40000)
    wm, status = FakeWindowManager(), []
    job = jobs.Job(lambda progress: mend.compute_normals(positions, k=16, progress=progress))
    driver = jobs.ModalDriver(job, wm, window=None, expected_stages=2, on_status=status.append)
    driver.start()
    assert wm.calls[0] == ("begin", 0, jobs.ModalDriver.PROGRESS_STEPS) and len(wm.timers) == 1
    assert _drive(driver) == "FINISHED"
    assert job.succeeded and job.result.shape == positions.shape
    assert np.array_equal(job.result, mend.compute_normals(positions, k=16))
    assert wm.calls[-1] == ("end",) and wm.timers == [] and status[-1] is None
    assert all(0 <= call[1] < jobs.ModalDriver.PROGRESS_STEPS for call in wm.calls if call[0] == "update")


def test_modal_driver_escape_cancels():
    positions, _ = sphere_with_cap_cut(200000)
    wm = FakeWindowManager()
    job = jobs.Job(lambda progress: mend.compute_normals(positions, k=32, progress=progress))
    driver = jobs.ModalDriver(job, wm, window=None)
    driver.start()
    assert _drive(driver, cancel_after=0) == "CANCELLED"
    assert isinstance(job.error, mend.Cancelled) and job.progress.cancelled
    assert wm.timers == [] and wm.calls[-1] == ("end",)


def test_modal_driver_reports_failure():
    wm = FakeWindowManager()

    def fail(progress):
        raise ValueError("bad cloud")

    driver = jobs.ModalDriver(jobs.Job(fail), wm, window=None)
    driver.start()
    assert _drive(driver) == "FAILED"
    assert str(driver.job.error) == "bad cloud" and wm.timers == []


def test_operators_run_synchronously_in_background():
    assert bpy.app.background
    obj = make_cloud_object()
    # invoke (what a button does) falls back to execute without a window: finished at once
    assert bpy.ops.mend.detect_holes("INVOKE_DEFAULT") == {"FINISHED"}
    assert len(obj.mend.loops) >= 1


# --------------------------------------------------------------------------- parameters and UI


def test_parameters_and_loops_survive_save_and_reload(tmp_path):
    obj = make_cloud_object()
    settings = obj.mend
    settings.threshold, settings.boundary_k, settings.seed = 0.65, 20, 42
    settings.detail, settings.operator, settings.hole_choice = False, "laplacian", "ALL"
    settings.voxel_size, settings.detail_iterations = 0.4, 12
    settings.display_mode, settings.max_diameter = "PROBABILITY", 2.5
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    settings.loops[0].fill = False
    loops = [(r.loop_id, r.kind, r.points, r.diameter, r.fill) for r in settings.loops]
    blend = tmp_path / "params.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    settings = bpy.data.objects["scan"].mend
    assert settings.threshold == pytest.approx(0.65) and settings.boundary_k == 20 and settings.seed == 42
    assert (settings.detail, settings.operator, settings.hole_choice) == (False, "laplacian", "ALL")
    assert settings.voxel_size == pytest.approx(0.4) and settings.detail_iterations == 12
    assert settings.display_mode == "PROBABILITY" and settings.max_diameter == pytest.approx(2.5)
    assert [(r.loop_id, r.kind, r.points, r.diameter, r.fill) for r in settings.loops] == loops


def test_the_properties_are_the_registry():
    # One property per registry option with its default, range and help; the rest are the
    # add-on's own (loops, the hole choice, display).
    rna = properties.MendObjectSettings.bl_rna.properties
    ui_only = {"loops", "loops_index", "detected_points", "spacing", "hole_choice", "min_diameter", "max_diameter",
               "display_mode", "point_radius", "last_report"}
    names = {p.identifier for p in rna} - {"rna_type", "name"}
    assert names == set(mend.OPTIONS) | ui_only
    for option in mend.OPTIONS.values():
        prop = rna[option.name]
        assert prop.description.startswith(option.help), option.name
        if option.kind == "choice":
            assert prop.default == option.default and [i.identifier for i in prop.enum_items] == list(option.choices)
        else:
            assert prop.default == pytest.approx(option.default), option.name
        if option.kind in ("real", "integer"):
            assert (prop.hard_min, prop.hard_max) == pytest.approx((option.minimum, option.maximum)), option.name


class FakeLayout:
    """Records what a panel draws (UILayout only exists while a region draws)."""

    def __init__(self, log):
        self.log, self.layout = log, self
        self.active = True
        self.use_property_split = False

    def _nested(self, *args, **kwargs):
        return FakeLayout(self.log)

    row = column = box = _nested

    def label(self, text="", icon="NONE"):
        self.log.append(("label", text))

    def prop(self, data, name, **kwargs):
        assert hasattr(data, name), name
        self.log.append(("prop", name))

    def operator(self, idname, text="", icon="NONE"):
        category, name = idname.split(".")
        assert hasattr(bpy.types, f"{category.upper()}_OT_{name}"), f"{idname} is not registered"
        self.log.append(("operator", idname))
        return type("Properties", (), {})()

    def template_list(self, list_id, name, data, collection, active_data, active_name, rows=5):
        assert hasattr(bpy.types, list_id) and hasattr(data, collection) and hasattr(active_data, active_name)
        self.log.append(("list", collection))


def _draw(panel_class):
    log = []
    panel_class.draw(FakeLayout(log), bpy.context)
    return log


def test_sub_panels_draw():
    obj = make_cloud_object()
    children = [panels.MEND_PT_detect, panels.MEND_PT_fill, panels.MEND_PT_display, panels.MEND_PT_advanced]
    for panel in children:
        assert panel.bl_parent_id == "MEND_PT_main" and panel.poll(bpy.context) and panel.is_registered
    assert ("operator", "mend.detect_holes") in _draw(panels.MEND_PT_detect)
    assert ("label", "No detection yet") in _draw(panels.MEND_PT_detect)
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    obj.mend.loops_index = 0
    log = _draw(panels.MEND_PT_detect)
    assert ("list", "loops") in log and ("operator", "mend.check_loops") in log
    fill_log = _draw(panels.MEND_PT_fill)
    assert ("operator", "mend.fill_holes") in fill_log and ("prop", "detail_on_every_point") in fill_log
    assert ("operator", "mend.display") in _draw(panels.MEND_PT_display)
    drawn = set()
    for panel in panels.ADVANCED_PANELS:
        assert panel.bl_parent_id == "MEND_PT_advanced"
        drawn |= {name for kind, name in _draw(panel) if kind == "prop"}
    main = {name for kind, name in log + fill_log + _draw(panels.MEND_PT_main) if kind == "prop"}
    assert set(mend.OPTIONS) <= drawn | main  # every option has a place in the UI
    assert drawn <= set(mend.OPTIONS)

    item_log = []
    panels.MEND_UL_loops.draw_item(None, bpy.context, FakeLayout(item_log), obj.mend, obj.mend.loops[0], 0, obj.mend,
                                   "loops_index")
    assert ("prop", "fill") in item_log
    bpy.ops.object.camera_add()
    assert not panels.MEND_PT_detect.poll(bpy.context)


def test_check_loops_operator():
    obj = make_cloud_object()
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    assert bpy.ops.mend.check_loops(action="NONE") == {"FINISHED"}
    assert not any(r.fill for r in obj.mend.loops)
    assert bpy.ops.mend.check_loops(action="HOLES") == {"FINISHED"}
    assert all(r.fill == (r.kind == "HOLE") for r in obj.mend.loops)


# --------------------------------------------------------------------------- display


def _filled_object():
    obj = make_cloud_object()
    obj.mend.hole_choice = "ALL"
    obj.mend.detail = False
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    assert bpy.ops.mend.fill_holes() == {"FINISHED"}
    return obj


@pytest.mark.parametrize("mode", ["DETAIL", "PROBABILITY", "FILLED"])
def test_display_builds_and_removes_its_nodes(mode):
    obj = _filled_object()
    if mode == "DETAIL":  # the fill ran without detail (all 0): signed values to colour
        bridge.write_attribute(obj.data.attributes, "detail", "FLOAT", np.linspace(-0.01, 0.02, len(obj.data.vertices)))
    other_material = bpy.data.materials.new("user material")
    obj.data.materials.append(other_material)
    obj.modifiers.new("user weld", "WELD")
    groups, materials = set(bpy.data.node_groups), set(bpy.data.materials)
    before = snapshot(obj)

    active_before = obj.data.attributes.active_color.name
    scene = bpy.context.scene
    assert scene.display.shading.color_type != "VERTEX"
    assert bpy.ops.mend.display(mode=mode) == {"FINISHED"}
    modifier = obj.modifiers[display.MODIFIER]
    assert modifier.type == "NODES"
    group = modifier.node_group
    kinds = {node.bl_idname for node in group.nodes}
    assert {"GeometryNodeInstanceOnPoints", "GeometryNodeRealizeInstances", "GeometryNodeSetMaterial",
            "NodeGroupInput", "NodeGroupOutput"} <= kinds
    (set_material,) = [n for n in group.nodes if n.bl_idname == "GeometryNodeSetMaterial"]
    material = set_material.inputs["Material"].default_value
    shader_nodes = {node.bl_idname: node for node in material.node_tree.nodes}
    assert shader_nodes["ShaderNodeAttribute"].attribute_name == display.COLOR_ATTRIBUTE
    principled = shader_nodes["ShaderNodeBsdfPrincipled"]
    assert principled.inputs["Base Color"].is_linked and compat.emission_color_input(principled).is_linked
    radius = modifier[compat.group_inputs(group)["Radius"].identifier]
    assert radius == pytest.approx(0.5 * obj.mend.spacing or display.point_radius(obj))

    # The colours: the palette of the attribute's values, the mesh's active colour ...
    values = bridge.read_attribute(obj.data.attributes[display.MODES[mode]]).astype(np.float32)
    low, high = display.value_range(mode, values)
    colors = bridge.read_attribute(obj.data.attributes[display.COLOR_ATTRIBUTE])
    assert np.allclose(colors, display.palette_colors(mode, values, low, high), atol=1e-6)
    assert obj.data.attributes.active_color.name == display.COLOR_ATTRIBUTE
    if mode == "DETAIL":
        assert low == pytest.approx(-high) and high > 0
        lowest, highest = colors[np.argmin(values)], colors[np.argmax(values)]
        assert lowest[2] > lowest[0] and highest[0] > highest[2]  # blue ... red
    if mode == "FILLED":
        filled = values > 0.5
        assert filled.any() and not filled.all()
        assert np.allclose(colors[filled], display.PALETTES["FILLED"][1][1])
        assert np.allclose(colors[~filled], display.PALETTES["FILLED"][0][1])
    # ... and what the viewport draws: one 20-face sphere per point carrying that colour, in a
    # mesh whose active colour it is (Solid view, Attribute), with Solid view set to Attribute.
    evaluated = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
    count = len(obj.data.vertices)
    assert len(evaluated.polygons) == 20 * count
    assert evaluated.attributes.active_color is not None
    assert evaluated.attributes.active_color.name == display.COLOR_ATTRIBUTE
    drawn = bridge.read_attribute(evaluated.attributes[display.COLOR_ATTRIBUTE])
    corners = np.empty(len(evaluated.loops), dtype=np.int32)
    evaluated.loops.foreach_get("vertex_index", corners)
    spheres = np.unique(corners)  # the sphere vertices, point by point (the input's are loose)
    assert len(spheres) == 12 * count and len(drawn) == 13 * count
    drawn = drawn[spheres].reshape(count, 12, 4)
    assert np.allclose(drawn, colors[:, None, :], atol=1e-6)
    assert scene.display.shading.color_type == "VERTEX"
    # a second show replaces the first
    assert bpy.ops.mend.display(mode=mode) == {"FINISHED"}
    assert [m.name for m in obj.modifiers].count(display.MODIFIER) == 1

    assert bpy.ops.mend.display_clear() == {"FINISHED"}
    assert display.MODIFIER not in obj.modifiers
    assert set(bpy.data.node_groups) == groups and set(bpy.data.materials) == materials
    assert snapshot(obj) == before and list(obj.data.materials) == [other_material]
    assert display.COLOR_ATTRIBUTE not in obj.data.attributes
    assert obj.data.attributes.active_color.name == active_before
    assert scene.display.shading.color_type != "VERTEX"
    assert not bpy.ops.mend.display_clear.poll()


def test_display_node_group_only_original_keeps_the_input_points():
    """The "before" picture: a sphere on every input point (filled = 0), none on new points."""
    obj = _filled_object()
    filled = bridge.read_attribute(obj.data.attributes["filled"])
    original = int((filled == 0).sum())
    assert 0 < original < len(filled)
    material = display.build_material("before")
    group = display.build_node_group("before", material, only_original=True)
    modifier = obj.modifiers.new("before", "NODES")
    modifier.node_group = group
    modifier[compat.group_inputs(group)["Radius"].identifier] = 0.01
    evaluated = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
    assert len(evaluated.polygons) == 20 * original


def test_display_without_attribute_reports():
    make_cloud_object()
    with pytest.raises(RuntimeError, match="run Detect Holes first"):
        bpy.ops.mend.display(mode="PROBABILITY")
    assert len(bpy.data.node_groups) == 0
