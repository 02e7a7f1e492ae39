"""The generic head in Blender, landmark files as empties on a scan, and the placement session."""

import json

import bpy
import numpy as np
import pytest
from conftest import landmarks_path, mesh_vertices, scan_object, scene_state
from mathutils import Vector


def test_add_generic_head():
    assert bpy.ops.mimic.add_generic_head() == {"FINISHED"}
    head = bpy.context.view_layer.objects.active
    assert head.type == "MESH" and len(head.data.vertices) == 11248
    assert head["mimic_template"] == "ict_skin"
    groups = {g.name: g.index for g in head.vertex_groups}
    assert {"face", "fitted", "zygomaticus_major_L", "masseter_R", "rigid"} <= set(groups)
    count = sum(1 for v in head.data.vertices for g in v.groups if g.group == groups["masseter_R"])
    import mimic

    t = mimic.operators.load_template()
    assert count == int(t.regions["masseter_R"].sum())
    assert set(groups) == set(t.regions)  # the shipped .blend is rebuilt with the template
    marks = [o for o in head.children if "mimic_landmark" in o]
    assert len(marks) == 128
    # Blender is Z up and the face looks toward -Y: the nose tip is the frontmost point.
    nose = next(o for o in marks if o["mimic_landmark"] == "ibug68_30")
    v = mesh_vertices(head)
    assert nose.location.y == pytest.approx(v[:, 1].min(), abs=0.003)
    assert nose.location.z > v[:, 2].mean()


def test_landmark_file_round_trip(tmp_path):
    scan = scan_object("S2_small_smile", convert_y_up=True)
    assert bpy.ops.mimic.import_landmarks(filepath=landmarks_path("S2_small_smile")) == {"FINISHED"}
    marks = [o for o in scan.children if "mimic_landmark" in o]
    assert [o["mimic_landmark"] for o in marks] == ["ibug68_%02d" % k for k in range(68)]
    assert marks[30].name == "S2_small_smile:ibug68_30" and marks[30]["mimic_anatomy"]
    assert scan["mimic_landmark_axes"] == "Y_UP"
    out = tmp_path / "back.json"
    assert bpy.ops.mimic.export_landmarks(filepath=str(out)) == {"FINISHED"}
    a = json.loads(open(landmarks_path("S2_small_smile")).read())
    b = json.loads(out.read_text())
    assert [p["name"] for p in b["landmarks"]] == [p["name"] for p in a["landmarks"]]
    assert b["units"] == "mm"
    pa = np.array([p["position"] for p in a["landmarks"]])
    pb = np.array([p["position"] for p in b["landmarks"]])
    assert np.abs(pa - pb).max() < 1e-4  # float32 in Blender, mm


def test_a_bad_landmark_file_changes_nothing(tmp_path):
    scan_object("S1_neutral")
    bpy.ops.mimic.import_landmarks(filepath=landmarks_path("S1_neutral"))
    before = scene_state()
    (tmp_path / "bad.json").write_text('{"units": "mm", "landmarks": [{"name": "a"}]}')
    with pytest.raises(RuntimeError, match="landmark 0 needs a 'name' and a 'position'"):
        bpy.ops.mimic.import_landmarks(filepath=str(tmp_path / "bad.json"))
    assert scene_state() == before


def test_fitting_from_the_scans_empties_matches_the_file():
    scan = scan_object("S3_neutral")
    bpy.context.scene.mimic.landmarks_path = landmarks_path("S3_neutral")
    bpy.context.scene.mimic.landmark_source = "FILE"
    assert bpy.ops.mimic.fit_template() == {"FINISHED"}
    from_file = mesh_vertices(bpy.data.objects["S3_neutral fitted"])
    bpy.context.view_layer.objects.active = scan
    bpy.ops.mimic.import_landmarks(filepath=landmarks_path("S3_neutral"))
    bpy.context.scene.mimic.landmarks_path = ""
    bpy.context.scene.mimic.landmark_source = "AUTO"
    assert bpy.ops.mimic.fit_template() == {"FINISHED"}
    from_empties = mesh_vertices(bpy.data.objects["S3_neutral fitted.001"])
    assert (
        json.loads(bpy.data.objects["S3_neutral fitted.001"]["mimic_fit"])["landmark_axes"]
        == "empties"
    )
    # The empties hold float32 positions: the fits agree to that precision, except where a match
    # or two tip over a rejection threshold.
    d = np.linalg.norm(from_empties - from_file, axis=1)
    assert np.median(d) < 0.01 and np.percentile(d, 99) < 0.1 and d.max() < 1.0


def test_placement_session_snaps_names_steps_and_cancels():
    from mimic.placement import PlacementSession

    scan = scan_object("S1_neutral")
    scan.location = (10.0, 0.0, 0.0)  # the ray is in world space, the landmark in the scan's
    bpy.context.view_layer.update()
    import mimic

    t = mimic.operators.load_template()
    names = t.landmark_sets["registration13"]
    s = PlacementSession(scan, names, {n: t.landmark_info[n]["anatomy"] for n in names})
    assert s.current == "ibug68_36" and "right eye, outer corner" in s.prompt()
    # A ray from in front of the nose straight back (the scan is Y up, facing +Z).
    truth = mimic.operators.read_landmarks(landmarks_path("S1_neutral")).positions[30]
    origin = Vector((truth[0] + 10.0, truth[1], truth[2] + 200.0))
    assert s.place(origin, Vector((0, 0, -1)))
    mark = next(o for o in scan.children if o.get("mimic_landmark") == "ibug68_36")
    hit = np.array(mark.location)
    assert abs(hit[0] - truth[0]) < 1e-3 and abs(hit[1] - truth[1]) < 1e-3
    assert abs(hit[2] - truth[2]) < 3.0  # on the scan's surface near the picked nose tip
    assert s.current == "ibug68_39"
    assert not s.place(origin + Vector((0, 500, 0)), Vector((0, 0, -1)))  # a miss: no step
    assert s.current == "ibug68_39"
    s.skip()
    assert s.current == "ibug68_42"
    s.back()
    s.back()
    assert s.current == "ibug68_36"
    s.cancel()
    assert not [o for o in scan.children if "mimic_landmark" in o]


def test_the_generic_head_comes_in_posed_and_sized_as_the_scan_beside_it():
    from conftest import landmarks_path, scan_object

    import mimic

    scan = scan_object("S2_neutral")  # millimetres, Y up, as the file has it
    bpy.context.scene.mimic.landmarks_path = landmarks_path("S2_neutral")
    assert bpy.ops.mimic.add_generic_head() == {"FINISHED"}
    head = bpy.context.view_layer.objects.active
    marks = {o["mimic_landmark"]: o.matrix_world.translation for o in head.children}
    picks = mimic.operators.read_landmarks(landmarks_path("S2_neutral"))
    picked = dict(zip(picks.names, picks.positions))
    # Set aside along the scan's x by a head width and a third: otherwise on the scan's points.
    offset = np.array(marks["ibug68_30"]) - picked["ibug68_30"]
    assert offset[0] > 150 and abs(offset[1]) < 5 and abs(offset[2]) < 5
    # A similarity only: the generic face, not this person's, so the points agree to some mm.
    for name in ("ibug68_36", "ibug68_45", "ibug68_48", "ibug68_54", "ibug68_08"):
        assert np.linalg.norm(np.array(marks[name]) - offset - picked[name]) < 12.0, name
    # Without landmarks it is only sized to the scan and set beside it.
    for o in list(bpy.data.objects):
        if o != scan:
            bpy.data.objects.remove(o)
    bpy.context.scene.mimic.property_unset("landmarks_path")
    bpy.context.view_layer.objects.active = scan
    assert bpy.ops.mimic.add_generic_head() == {"FINISHED"}
    head = bpy.context.view_layer.objects.active
    size = np.array(head.dimensions)
    assert 0.5 < size.max() / max(scan.dimensions) < 2.0


def _ray_at(point):
    """A ray from in front of the face (the scan is Y up, facing +Z) straight back at `point`."""
    return Vector((point[0], point[1], point[2] + 300.0)), Vector((0, 0, -1))


def _halves(t):
    """The ibug68 set as the midline, the subject's right side, then their partners."""
    partners = t.landmark_partners
    names = t.landmark_sets["ibug68"]
    midline = [n for n in names if n not in partners]
    right = [n for n in names if n in partners and n < partners[n]]
    return midline, right, [partners[n] for n in right]


def test_mirroring_places_each_pick_s_partner_and_skips_it():
    import mimic
    from mimic.placement import PlacementSession

    scan = scan_object("S1_neutral")
    t = mimic.operators.load_template()
    truth = mimic.operators.read_landmarks(landmarks_path("S1_neutral"))
    midline, right, left = _halves(t)
    assert len(midline) == 10 and len(right) == len(left) == 29
    names = midline + right + left
    s = PlacementSession(scan, names, {}, t, mirror=True)
    assert "M mirror on" in s.prompt()
    missed = _place(s, truth, midline + right)
    # Every partner of a pick was placed by mirroring and skipped: what is left to place are
    # the partners of the points the rays missed.
    assert len(missed) < 5
    partners = t.landmark_partners
    assert s.mirrored == {partners[n] for n in right if n not in missed}
    assert s.current == next((partners[n] for n in right if n in missed), None)
    marks = {o["mimic_landmark"]: np.array(o.location) for o in scan.children}
    errors = [np.linalg.norm(marks[n] - truth.positions[truth.names.index(n)]) for n in s.mirrored]
    assert np.median(errors) < 4.0  # a proposal, snapped to the scan: faces are not symmetric
    # Going back and placing a mirrored point by hand makes it the artist's own.
    s.index = len(names) - 1
    assert s.current == left[-1] and left[-1] in s.mirrored
    assert s.place(*_ray_at(truth.positions[truth.names.index(left[-1])]))
    assert left[-1] not in s.mirrored
    # The picture: the face from the front with the set on it, the next one in red.
    s.index = names.index("ibug68_00")
    pic = s.picture(190, 230)
    placed = len(s.placed)
    assert len(pic["placed"]) == placed and len(pic["to place"]) == 68 - placed
    assert 0 <= pic["face"].min() and pic["face"][:, 0].max() <= 190.0 + 1e-9
    # The subject's right (the jaw's first point) is on the viewer's left.
    assert pic["current"][0] < 40.0
    s.cancel()
    assert not [o for o in scan.children if "mimic_landmark" in o]


def test_mirroring_can_be_turned_on_halfway():
    import mimic
    from mimic.placement import PlacementSession

    scan = scan_object("S1_neutral")
    t = mimic.operators.load_template()
    truth = mimic.operators.read_landmarks(landmarks_path("S1_neutral"))
    midline, right, left = _halves(t)
    s = PlacementSession(scan, midline + right + left, {}, t, mirror=False)
    missed = _place(s, truth, midline + right)
    assert s.current == left[0] and not s.mirrored
    s.toggle_mirror()
    partners = t.landmark_partners
    assert s.mirror and s.mirrored == {partners[n] for n in right if n not in missed}
    assert s.current == next((partners[n] for n in right if n in missed), None)


def _place(session, truth, names) -> list:
    """Clicks each landmark at its true position from the front; skips (and returns) those
    whose ray misses the scan (a hole there)."""
    missed = []
    for n in names:
        assert session.current == n
        if not session.place(*_ray_at(truth.positions[truth.names.index(n)])):
            session.skip()
            missed.append(n)
    return missed
