"""The template's UV layout at every level, OBJ texture coordinates, and the scan's colour baked
onto a head's UV map (operators/bake.py): exact on tiny fixtures, and on a shipped person's
coloured scan against its truth."""

import numpy as np
import pytest
from conftest import OFF_SPAN

from mimic.operators import Mesh, load_template, read_mesh, write_mesh
from mimic.operators._native import core
from mimic.operators.bake import bake_scan_colour, pack_tiles, rasterize, uv_tiles
from mimic.operators.errors import InputError
from mimic.operators.template import head_corner_uv

# A unit square of two triangles, its UVs its own x and y.
SQUARE_V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
SQUARE_F = np.array([[0, 1, 2], [0, 2, 3]])
SQUARE_UV = SQUARE_V[SQUARE_F][:, :, :2]


def test_the_template_ships_ict_s_uv_layout_on_two_udim_tiles():
    t = load_template()
    assert t.corner_uv.shape == (len(t.faces), 3, 2)
    assert t.corner_uv.min() >= 0.0 and t.corner_uv.max() <= 2.0
    assert uv_tiles(t.corner_uv) == (2, 1)
    # The face is on the first tile, the back of the head and the neck on the second.
    second = np.unique(t.faces[(t.corner_uv[:, :, 0] >= 1).all(axis=1)])
    assert t.regions["face"][second].mean() < 0.15
    assert not np.any(
        (t.corner_uv[:, :, 0] >= 1).any(axis=1) & (t.corner_uv[:, :, 0] < 1).any(axis=1)
    )
    # Corners of one vertex share its coordinates except along seams: most vertices have one.
    per_vertex = {}
    for v, uv in zip(t.faces.ravel(), map(tuple, t.corner_uv.reshape(-1, 2))):
        per_vertex.setdefault(v, set()).add(uv)
    single = np.mean([len(s) == 1 for s in per_vertex.values()])
    assert single > 0.95


@pytest.mark.parametrize("level", [1, 2])
def test_refined_uvs_follow_the_refined_faces_corner_for_corner(level):
    t = load_template()
    at = t.at(level)
    uv, faces = at.corner_uv, at.faces
    assert uv.shape == (len(faces), 3, 2)
    # Each refined UV point belongs to one refined vertex: the layouts' faces correspond.
    owner = {}
    for key, v in zip(map(tuple, uv.reshape(-1, 2)), faces.ravel()):
        assert owner.setdefault(key, v) == v

    # A refined triangle's UV corners are its parent's linear midpoints: areas split by 4.
    def area(c):
        e1, e2 = c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]
        return np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) / 2

    assert area(uv).sum() == pytest.approx(area(t.corner_uv).sum(), rel=1e-9)
    assert np.array_equal(head_corner_uv(t, faces), uv)
    assert head_corner_uv(t, faces[::-1]) is None
    assert head_corner_uv("no such template", faces) is None


def test_obj_texture_coordinates_survive_a_round_trip_through_quads(tmp_path):
    (tmp_path / "q.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n"
    )
    m = read_mesh(tmp_path / "q.obj")
    assert m.corner_uv.shape == (2, 3, 2)
    # Each corner's UV is its vertex's position here.
    assert np.array_equal(m.corner_uv, m.vertices[m.faces][:, :, :2])
    write_mesh(tmp_path / "back.obj", m)
    back = read_mesh(tmp_path / "back.obj")
    assert np.array_equal(back.faces, m.faces) and np.allclose(back.corner_uv, m.corner_uv)
    # Without texture coordinates on every face there are none.
    (tmp_path / "part.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nf 1 2 3\n")
    assert read_mesh(tmp_path / "part.obj").corner_uv is None
    (tmp_path / "bad.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nf 1/1 2/5 3/1\n")
    with pytest.raises(InputError, match="texture coordinate 5"):
        read_mesh(tmp_path / "bad.obj")


def test_rasterize_covers_the_square_s_texels_once_each():
    ids, tri, bary = rasterize(SQUARE_UV, 16)
    assert np.array_equal(ids, np.arange(256))
    assert np.allclose(bary.sum(axis=1), 1.0) and bary.min() >= -1e-9
    x, y = ids % 16, ids // 16
    # The diagonal x = y belongs to the first triangle that holds it.
    assert np.all(tri[x > y] == 0) and np.all(tri[x < y] == 1)


def test_vertex_colours_bake_exactly_where_they_vary_linearly():
    # The scan: the same square just below the head, its red the x coordinate, its green the y.
    scan_v = SQUARE_V - [0, 0, 0.5]
    colours = np.c_[scan_v[:, 0], scan_v[:, 1], np.full(4, 0.25)]
    head_v = SQUARE_V * 1.0
    b = bake_scan_colour(
        head_v, SQUARE_F, SQUARE_UV, scan_v, SQUARE_F, vertex_colours=colours, size=256
    )
    assert b.coverage == 1.0 and b.median_distance_mm == pytest.approx(0.5)
    centres = (np.arange(256) + 0.5) / 256
    assert np.abs(b.pixels[:, :, 0] - centres[None, :]).max() < 1e-6
    assert np.abs(b.pixels[:, :, 1] - centres[:, None]).max() < 1e-6
    assert np.all(b.pixels[:, :, 2] == 0.25) and np.all(b.pixels[:, :, 3] == 1.0)
    # Out of reach, nothing comes from the scan and the fill is grey.
    far = bake_scan_colour(
        head_v + [0, 0, 5],
        SQUARE_F,
        SQUARE_UV,
        scan_v,
        SQUARE_F,
        vertex_colours=colours,
        size=256,
    )
    assert far.coverage == 0.0 and np.allclose(far.pixels[:, :, :3], 0.5)


def test_a_texture_bakes_through_the_scan_s_own_uvs():
    # The scan's UVs are mirrored in x: the head's texture must come out mirrored back.
    scan_uv = SQUARE_UV.copy()
    scan_uv[:, :, 0] = 1.0 - scan_uv[:, :, 0]
    n = 64
    texture = np.zeros((n, n, 3))
    texture[:, :, 0] = ((np.arange(n) + 0.5) / n)[None, :]  # red = u of the scan's texture
    b = bake_scan_colour(
        SQUARE_V,
        SQUARE_F,
        SQUARE_UV,
        SQUARE_V,
        SQUARE_F,
        texture=texture,
        scan_corner_uv=scan_uv,
        size=256,
    )
    centres = (np.arange(256) + 0.5) / 256
    inner = slice(8, -8)  # away from the texture's wrapped edge
    assert np.abs(b.pixels[:, inner, 0] - (1.0 - centres[inner])[None, :]).max() < 1e-6


def test_bad_input_is_named():
    kw = dict(vertex_colours=np.zeros((4, 3)))
    with pytest.raises(InputError, match="no UV layout"):
        bake_scan_colour(SQUARE_V, SQUARE_F, None, SQUARE_V, SQUARE_F, **kw)
    with pytest.raises(InputError, match="not 100"):
        bake_scan_colour(SQUARE_V, SQUARE_F, SQUARE_UV, SQUARE_V, SQUARE_F, size=100, **kw)
    with pytest.raises(InputError, match="one RGB per vertex"):
        bake_scan_colour(
            SQUARE_V, SQUARE_F, SQUARE_UV, SQUARE_V, SQUARE_F, vertex_colours=np.zeros((3, 3))
        )
    with pytest.raises(InputError, match="one of them"):
        bake_scan_colour(SQUARE_V, SQUARE_F, SQUARE_UV, SQUARE_V, SQUARE_F)
    with pytest.raises(InputError, match="no texture coordinates"):
        bake_scan_colour(
            SQUARE_V, SQUARE_F, SQUARE_UV, SQUARE_V, SQUARE_F, texture=np.zeros((4, 4, 3))
        )
    with pytest.raises(InputError, match="NaN"):
        bad = np.zeros((4, 3))
        bad[1, 1] = np.nan
        bake_scan_colour(SQUARE_V, SQUARE_F, SQUARE_UV, SQUARE_V, SQUARE_F, vertex_colours=bad)


def test_a_coloured_scan_bakes_onto_its_person_s_true_head():
    """O1's neutral scan has the skin's colour; its true head (the truth file's skin, in the
    scan's frame) baked from it shows, at each vertex's texel, the colour of the scan point at
    that vertex."""
    t = load_template()
    truth = np.load(OFF_SPAN / "O1_neutral_truth.npz")
    scan = read_mesh(OFF_SPAN / "O1_neutral.ply.xz")
    head = truth["skin"]
    packed, tiles = pack_tiles(t.corner_uv)
    assert tiles == (2, 1) and packed.max() <= 1.0
    assert np.allclose(packed[:, :, 0] * 2, t.corner_uv[:, :, 0])

    def bake(vertices, size):
        return bake_scan_colour(
            vertices,
            t.faces,
            packed,
            scan.vertices,
            scan.faces,
            vertex_colours=scan.colours / 255.0,
            size=size,
            tiles=tiles,
        )

    b = bake(head, 1024)
    assert b.tiles == (2, 1) and b.pixels.shape == (1024, 2048, 4)
    # The scanner saw most of the face (the first tile) and little of the back of the head.
    face = b.covered[:, :1024].sum() / b.inside[:, :1024].sum()
    back = b.covered[:, 1024:].sum() / b.inside[:, 1024:].sum()
    assert face > 0.85 and back < 0.3 and 0.5 < b.coverage < 0.8
    assert b.median_distance_mm < 0.1
    uv = np.zeros((len(head), 2))
    uv[t.faces.ravel()] = t.corner_uv.reshape(-1, 2)
    px = np.clip((uv * 1024).astype(int), 0, [2047, 1023])
    baked = b.pixels[px[:, 1], px[:, 0], :3]
    idx, dist = core.KdTree(scan.vertices).nearest(head)
    on_scan = np.asarray(dist) < 0.5
    assert on_scan.sum() > 3000
    error = np.abs(baked - scan.colours[np.asarray(idx)] / 255.0).max(axis=1)[on_scan]
    assert np.median(error) < 0.01 and np.percentile(error, 90) < 0.05
    # A head moved well clear of the scan takes nothing from it.
    assert bake(head + [50.0, 50.0, 50.0], 256).coverage < 0.05


def test_an_obj_head_written_by_a_fit_keeps_the_template_s_uvs(tmp_path):
    t = load_template()
    mesh = Mesh(t.vertices, t.faces, {"template": t.name}, corner_uv=t.corner_uv)
    write_mesh(tmp_path / "head.obj", mesh)
    back = read_mesh(tmp_path / "head.obj")
    assert np.array_equal(back.faces, t.faces)
    assert np.abs(back.corner_uv - t.corner_uv).max() < 1e-6
