import json

import numpy as np
import pytest
from conftest import DATA

from mimic.operators import load_template
from mimic.operators.template import Template, template_from_dict


def test_ict_skin_template(template):
    assert template.name == "ict_skin"
    assert template.num_vertices == 11248
    assert template.faces.shape == (22288, 3)  # ICT's 11,144 skin quads, triangulated
    assert template.regions["face"].sum() == 9409 and template.regions["face"][:9409].all()
    # In mm: head and neck are about 34 cm tall, and the face looks toward +Z.
    size = template.vertices.max(axis=0) - template.vertices.min(axis=0)
    assert 300 < size[1] < 380
    nose_tip = template.landmark_positions(["ibug68_30"])[0]
    assert nose_tip[2] > template.vertices[:, 2].mean() + 50


def test_ibug68_landmarks_match_ict_vertex_indices(template):
    ids = json.loads((DATA / "source" / "ict" / "vertex_indices.json").read_text())[
        "idx_to_landmark_verts"
    ]
    ibug = ["ibug68_%02d" % k for k in range(68)]
    assert template.landmark_names[:68] == ibug
    assert template.landmark_corners[:68, 0].tolist() == ids
    assert np.array_equal(template.landmark_positions(ibug), template.vertices[ids])
    assert template.landmark_sets["ibug68"] == ibug


def test_region_survives_subdivision(template):
    face1 = template.at(1).region("face")
    assert len(face1) == template.at(1).subdivision.num_refined_vertices
    assert face1[:11248].tolist() == template.regions["face"].tolist()
    # Edge midpoints on the face join it; the refined face grows roughly 4x.
    assert 3.5 < face1.sum() / template.regions["face"].sum() < 4.5
    with pytest.raises(ValueError, match="has no region 'ears'; it has analysis, border"):
        template.at(0).region("ears")


def test_a_custom_template_with_barycentric_landmarks(tmp_path):
    (tmp_path / "tet.obj").write_text(
        "v 0 0 0\nv 10 0 0\nv 0 10 0\nv 0 0 10\n" "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
    )
    doc = {
        "format": "mimic-template",
        "version": 1,
        "name": "tet",
        "units": "cm",
        "mesh": "tet.obj",
        "landmarks": [
            {"name": "apex", "vertex": 3},
            {"name": "mid", "triangle": 3, "barycentric": [0.25, 0.25, 0.5]},
        ],
        "regions": {"base": {"vertices": [0, 1, 2]}},
    }
    t = template_from_dict(doc, tmp_path)
    assert np.allclose(t.landmark_positions(["apex"]), [[0, 0, 100]])  # cm -> mm
    assert np.allclose(t.landmark_positions(["mid"]), [[25, 25, 50]])
    assert t.regions["base"].tolist() == [True, True, True, False]
    (tmp_path / "template.json").write_text(json.dumps(doc))
    assert load_template(tmp_path).num_vertices == 4


@pytest.mark.parametrize(
    "change, message",
    [
        ({"format": "other"}, "not a Mimic template"),
        ({"units": "unknown"}, "must declare its units"),
        ({"landmarks": [{"name": "x", "vertex": 9}]}, r"vertex 9 is outside \[0, 4\)"),
        ({"landmarks": [{"name": "x", "triangle": 0, "barycentric": [1, 1, 1]}]}, "summing to 1"),
        ({"landmarks": [{"name": "x"}]}, "needs a 'vertex'"),
        ({"regions": {"r": {"ranges": [[0, 9]]}}}, "outside"),
        ({"landmark_sets": {"s": ["nope"]}}, "names unknown landmarks nope"),
    ],
)
def test_bad_templates(tmp_path, change, message):
    (tmp_path / "tet.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
    )
    doc = {"format": "mimic-template", "units": "mm", "mesh": "tet.obj", "landmarks": []}
    doc.update(change)
    with pytest.raises(ValueError, match=message):
        template_from_dict(doc, tmp_path)


def test_unknown_template_names_the_shipped_ones():
    with pytest.raises(
        ValueError, match="not one of the shipped templates \\(ict_skin, mediapipe_face\\)"
    ):
        load_template("no_such_head")


def test_the_template_heads_were_fitted_to(template):
    from mimic.operators.template import template_of

    assert template_of({"a.ply": None, "b.ply": None}).name == "ict_skin"  # nothing recorded
    assert template_of({"a.ply": "ict_skin", "b.ply": None}, template) is template
    with pytest.raises(ValueError, match="a.ply on ict_skin, b.ply on other"):
        template_of({"a.ply": "ict_skin", "b.ply": "other"})
    with pytest.raises(ValueError, match="a.ply were fitted to other, not to template ict_skin"):
        template_of({"a.ply": "other"}, template)


def test_a_shaped_copy_measures_the_mirror_on_the_generic_head(template):
    # Two templates of their own (the fixture's levels are shared by every test). On one, a
    # person-shaped copy asks for the refined mirror map first: it is still the generic head's,
    # as the other template's, while the copy's rest shape is its own.
    def own():
        t = template
        return Template(
            t.name,
            t.vertices,
            t.faces,
            list(t.landmark_names),
            t.landmark_corners,
            t.landmark_weights,
            dict(t.regions),
            dict(t.landmark_sets),
            dict(t.landmark_info),
            t.path,
            t.mirror,
            dict(t.region_info),
        )

    first, second = own(), own()
    lopsided = first.vertices * np.array([1.15, 1.0, 1.0]) + np.array([4.0, 0.0, 0.0])
    person = first.with_shape(lopsided)
    mirror = person.at(1).mirror
    assert np.array_equal(mirror, second.at(1).mirror)
    assert np.array_equal(first.at(1).mirror, mirror)
    assert not np.allclose(person.at(1).rest, first.at(1).rest)
    assert person.at(1).topology is first.at(1).topology  # built once, shared


def test_vertex_counts_are_the_refined_levels_without_refining():
    t = load_template()
    counts = t.vertex_counts()
    assert counts[0] == t.num_vertices == 11248
    assert counts[:3] == [t.at(k).num_vertices for k in range(3)]
