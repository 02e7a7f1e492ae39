import gzip
import lzma

import numpy as np
import pytest
from conftest import SCANS

from mimic.operators import Mesh, read_mesh, write_mesh
from mimic.operators.mesh_io import triangulate

SQUARE = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 1.0]], float)


def test_ply_binary_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(1)
    m = Mesh(rng.normal(size=(50, 3)), rng.integers(0, 50, size=(40, 3)))
    write_mesh(tmp_path / "m.ply", m)
    back = read_mesh(tmp_path / "m.ply")
    assert np.array_equal(back.vertices, m.vertices) and np.array_equal(back.faces, m.faces)
    assert not (tmp_path / "m.ply.part").exists()


def test_ply_ascii_big_endian_quads_and_extra_properties(tmp_path):
    ascii_ply = (
        "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n"
        "property float z\nproperty uchar red\nelement face 2\nproperty uchar flags\n"
        "property list uchar int vertex_indices\nend_header\n"
        + "".join(f"{x} {y} {z} 7\n" for x, y, z in SQUARE)
        + "0 4 0 1 2 3\n1 3 0 1 4\n"
    )
    (tmp_path / "a.ply").write_text(ascii_ply)
    a = read_mesh(tmp_path / "a.ply")
    assert np.allclose(a.vertices, SQUARE)
    assert a.num_faces == 3  # the quad became two triangles
    header = (
        b"ply\nformat binary_big_endian 1.0\nelement vertex 5\nproperty double x\n"
        b"property double y\nproperty double z\nelement face 2\n"
        b"property list uchar uint vertex_indices\nend_header\n"
    )
    faces = np.array([4, 0, 1, 2, 3], ">u4")
    body = (
        SQUARE.astype(">f8").tobytes()
        + b"\x04"
        + faces[1:].tobytes()
        + b"\x03"
        + np.array([0, 1, 4], ">u4").tobytes()
    )
    (tmp_path / "b.ply").write_bytes(header + body)
    b = read_mesh(tmp_path / "b.ply")
    assert np.array_equal(b.vertices, SQUARE) and b.num_faces == 3
    assert np.array_equal(np.sort(b.faces[-1]), [0, 1, 4])


def test_vertex_colours_are_read_as_bytes_and_written_back(tmp_path):
    # uchar colours as they are; a signed char holds the same byte (a reader that takes it as
    # signed gets 200 as -56); floats in [0, 1] scaled to bytes.
    rgb = np.array([[200, 0, 255], [1, 2, 3], [128, 64, 32], [0, 0, 0], [255, 255, 255]], np.uint8)
    for kind, column in (("uchar", rgb), ("char", rgb.view(np.int8)), ("float", rgb / 255.0)):
        dtype = {"uchar": "u1", "char": "i1", "float": "<f4"}[kind]
        header = (
            "ply\nformat binary_little_endian 1.0\nelement vertex 5\nproperty float x\n"
            "property float y\nproperty float z\n"
            + "".join(f"property {kind} {c}\n" for c in ("red", "green", "blue"))
            + "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
        ).encode()
        vert = np.zeros(5, [("p", "<f4", (3,)), ("c", dtype, (3,))])
        vert["p"], vert["c"] = SQUARE, column
        face = b"\x03" + np.array([0, 1, 4], "<i4").tobytes()
        (tmp_path / f"{kind}.ply").write_bytes(header + vert.tobytes() + face)
        m = read_mesh(tmp_path / f"{kind}.ply")
        assert m.colours.dtype == np.uint8 and np.array_equal(m.colours, rgb), kind
    write_mesh(tmp_path / "out.ply", m)
    back = read_mesh(tmp_path / "out.ply")
    assert np.array_equal(back.colours, rgb) and np.array_equal(back.vertices, m.vertices)
    assert read_mesh(tmp_path / "uchar.ply").faces.tolist() == [[0, 1, 4]]


def test_a_compressed_scan_reads_as_its_plain_copy(tmp_path):
    # Plain files are mapped by plyfile; compressed ones go through a temporary copy.
    packed = SCANS / "S1_neutral.ply.xz"
    plain = tmp_path / "scan.ply"
    plain.write_bytes(lzma.decompress(packed.read_bytes()))
    a, b = read_mesh(plain), read_mesh(packed)
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
    assert a.num_vertices > 10000 and a.colours is None


def test_obj_with_slashes_negative_indices_and_compression(tmp_path):
    text = (
        "# test\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n"
        "f 1/1/1 2/1/1 3/1/1 4/1/1\nf -4 -3 -1\n"
    )
    for name, data in [
        ("m.obj", text.encode()),
        ("m.obj.gz", gzip.compress(text.encode())),
        ("m.obj.xz", lzma.compress(text.encode())),
    ]:
        (tmp_path / name).write_bytes(data)
        m = read_mesh(tmp_path / name)
        assert m.num_vertices == 4 and m.num_faces == 3, name
        assert np.array_equal(m.faces[2], [0, 1, 3])


def test_obj_texture_coordinates_follow_each_corner_through_the_triangulation(tmp_path):
    # A quad, a triangle and a pentagon, each with texture coordinates of its own at a shared
    # vertex (a seam), and one face counting its coordinates back from the last read.
    text = (
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\nv 3 0.5 0\n"
        + "".join(f"vt {k / 10} {k / 100}\n" for k in range(1, 13))
        + "f 1/1 2/2 3/3 4/4\nf 2/5 5/6 3/7\nf 5/8 7/9 6/10 3/11 -6/-1\n"
    )
    (tmp_path / "m.obj").write_text(text)
    m = read_mesh(tmp_path / "m.obj")
    uv_of = [{0: 1, 1: 2, 2: 3, 3: 4}, {1: 5, 4: 6, 2: 7}, {4: 8, 6: 9, 5: 10, 2: 11, 1: 12}]
    of_face = [0, 0, 1, 2, 2, 2]
    assert m.corner_uv.shape == (6, 3, 2)
    for f, tri in enumerate(m.faces):
        want = [[uv_of[of_face[f]][v] / 10, uv_of[of_face[f]][v] / 100] for v in tri]
        assert np.allclose(m.corner_uv[f], want, rtol=0, atol=1e-12), f


def test_the_formats_that_keep_texture_coordinates_are_the_ones_written_with_them(tmp_path):
    from mimic.operators.mesh_io import keeps_uv

    m = Mesh(
        np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float),
        np.array([[0, 1, 2]]),
        corner_uv=np.array([[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]]),
    )
    for name in ("head.obj", "head.OBJ", "head.ply"):
        write_mesh(tmp_path / name, m)
        back = read_mesh(tmp_path / name)
        assert keeps_uv(name) == (back.corner_uv is not None), name
    assert np.array_equal(read_mesh(tmp_path / "head.obj").corner_uv, m.corner_uv)
    assert not keeps_uv("head.stl") and not keeps_uv("head")


def _line_by_line(monkeypatch, path):
    """read_mesh as the OBJ reader's line-by-line path reads the file."""
    from mimic.operators import mesh_io

    with monkeypatch.context() as m:
        m.setattr(mesh_io, "_read_uniform_obj", lambda lines: None)
        return read_mesh(path)


def test_a_uniform_obj_reads_as_the_line_by_line_reader_reads_it(tmp_path, monkeypatch):
    # Quads with v/vt/vn corners and the template's own head (quads with v/vt) take the
    # one-pass reader; a file it does not cover (uneven spacing, a vertex colour, a face
    # counted back, mixed corner layouts, a comment after a face) falls back, and both read
    # the same mesh.
    from mimic.operators.mesh_io import _read_uniform_obj
    from mimic.operators.template import DEFAULT_TEMPLATE, TEMPLATES_DIR

    quads = (
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\n"
        + "".join(f"vt {k / 10} {k / 100}\n" for k in range(1, 9))
        + "vn 0 0 1\nf 1/1/1 2/2/1 3/3/1 4/4/1\nf 2/5/1 5/6/1 6/7/1  3/8/1\n"
    )
    (tmp_path / "quads.obj").write_text(quads)  # two spaces between two corners
    (tmp_path / "uniform.obj").write_text(quads.replace("  ", " "))
    (tmp_path / "colour.obj").write_text("v 0 0 0 1 0 0\nv 1 0 0 1 0 0\nv 0 1 0 1 0 0\nf 1 2 3\n")
    (tmp_path / "back.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n")
    (tmp_path / "note.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3 # a note\n")
    # As many corners and slashes as a uniform file has, but one corner v/vt/vn and one v.
    odd = quads.split("vn")[0] + "f 1/1 2/2/1 3/3 4\nf 2/5 5/6 6/7 3/8\n"
    (tmp_path / "odd.obj").write_text(odd)
    head = TEMPLATES_DIR / DEFAULT_TEMPLATE / "head.obj"
    others = ("quads", "uniform", "colour", "back", "odd")
    for path in [head, *(tmp_path / f"{n}.obj" for n in others)]:
        one_pass = _read_uniform_obj(path.read_text().splitlines()) is not None
        assert one_pass == (path.stem in ("head", "uniform")), path.name
        a, b = read_mesh(path), _line_by_line(monkeypatch, path)
        assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
        assert (a.corner_uv is None) == (b.corner_uv is None), path.name
        if a.corner_uv is not None:
            assert np.array_equal(a.corner_uv, b.corner_uv), path.name
    m = read_mesh(tmp_path / "uniform.obj")
    assert m.num_faces == 4 and m.corner_uv[0, 0].tolist() == [0.1, 0.01]
    assert read_mesh(head).corner_uv.shape == (22288, 3, 2)
    with pytest.raises(ValueError, match="note.obj"):
        read_mesh(tmp_path / "note.obj")


def test_quads_split_along_the_shorter_diagonal():
    v = np.array([[0, 0, 0], [3, 0, 0], [3.2, 1, 0], [0, 1, 0]], float)  # 0-2 longer than 1-3
    tris = triangulate(np.array([[0, 1, 2, 3]]), v)
    assert {tuple(t) for t in tris} == {(0, 1, 3), (1, 2, 3)}
    fan = triangulate([np.array([0, 1, 2, 3, 4])], np.zeros((5, 3)))
    assert fan.tolist() == [[0, 1, 2], [0, 2, 3], [0, 3, 4]]


def test_the_shipped_scan_reads_from_xz(scan_data):
    s = scan_data("S1_neutral")
    assert s.mesh.num_vertices == 103583 and s.mesh.num_faces == 204455


def test_bad_files_get_named_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no mesh file"):
        read_mesh(tmp_path / "missing.ply")
    (tmp_path / "empty.obj").write_text("# nothing\n")
    with pytest.raises(ValueError, match=r"empty.obj: the mesh is empty"):
        read_mesh(tmp_path / "empty.obj")
    (tmp_path / "bad.ply").write_bytes(b"not a ply")
    with pytest.raises(ValueError, match="bad.ply: not a PLY file"):
        read_mesh(tmp_path / "bad.ply")
    (tmp_path / "short.ply").write_bytes(
        b"ply\nformat binary_little_endian 1.0\nelement vertex 10\n"
        b"property float x\nproperty float y\nproperty float z\n"
        b"end_header\n" + b"\0" * 20
    )
    with pytest.raises(ValueError, match="ends inside the vertex element"):
        read_mesh(tmp_path / "short.ply")
    (tmp_path / "nan.obj").write_text("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(ValueError, match="nan.obj: `vertices` contains NaN"):
        read_mesh(tmp_path / "nan.obj")
    (tmp_path / "idx.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    with pytest.raises(ValueError, match="refers to vertex 8"):
        read_mesh(tmp_path / "idx.obj")
    with pytest.raises(ValueError, match="can write .ply or .obj"):
        write_mesh(tmp_path / "m.stl", Mesh(SQUARE, [[0, 1, 2]]))
