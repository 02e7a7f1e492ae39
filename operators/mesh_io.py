"""Reading and writing triangle meshes: PLY (ASCII and binary) and OBJ, optionally compressed
(.gz, .xz, .bz2). Other formats go through meshio when it is installed.

PLY files are read by plyfile (bundled with the add-on: third_party/README.md), memory-mapped
from the file, or from a temporary copy of a compressed one. They are written here: plyfile's
writer walks the faces in Python, far slower than one NumPy buffer (bench/run speed). Vertex
colours (uchar, or float in [0, 1]) are kept as `Mesh.colours`.

Polygons are triangulated on reading (quads along their shorter diagonal), so every mesh in the
pipeline is a triangle mesh with float64 vertices and int32 faces. An OBJ's texture coordinates
come along as `Mesh.corner_uv`, one UV per corner of each triangle, and are written back.
"""

from __future__ import annotations

import bz2
import gzip
import io
import lzma
import os
import re
import sys
import tempfile
import warnings
import zlib
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import validate
from .errors import InputError, describe_os_error
from .outputs import write_atomic

_COMPRESSION = {".gz": gzip.decompress, ".xz": lzma.decompress, ".bz2": bz2.decompress}


@dataclass
class Mesh:
    """A triangle mesh. ``vertices`` (N,3) float64; ``faces`` (F,3) int32, possibly empty for a
    point cloud. ``meta`` holds what Mimic records in the files it writes (the template and the
    subdivision level of a fitted head), and reads back."""

    vertices: np.ndarray
    faces: np.ndarray
    meta: dict = field(default_factory=dict)
    #: (N,3) uint8 RGB per vertex, or None
    colours: np.ndarray | None = None
    #: (F,3,2) float64 texture coordinates per corner of each face, or None
    corner_uv: np.ndarray | None = None

    def __post_init__(self):
        self.vertices = validate.points("vertices", self.vertices)
        if self.colours is not None:
            c = np.asarray(self.colours)
            if c.shape != (len(self.vertices), 3) or c.dtype != np.uint8:
                raise InputError(
                    f"colours should be ({len(self.vertices)}, 3) uint8, one RGB per vertex; "
                    f"got {c.shape} {c.dtype}"
                )
            self.colours = c
        faces = np.asarray(self.faces)
        if faces.size == 0:
            self.faces = np.zeros((0, 3), np.int32)
        else:
            self.faces = validate.triangles("faces", faces, len(self.vertices))
        if self.corner_uv is not None:
            self.corner_uv = validate.corner_uv(
                "texture coordinates", self.corner_uv, len(self.faces)
            )

    @property
    def num_vertices(self) -> int:
        return len(self.vertices)

    @property
    def num_faces(self) -> int:
        return len(self.faces)


def read_mesh(path: str | os.PathLike) -> Mesh:
    """Reads a .ply or .obj file (or one of them compressed as .gz, .xz or .bz2) into a triangle
    Mesh.

    Raises InputError naming the file when it cannot be read or parsed, is truncated or
    corrupt, has no known suffix or holds no vertices, and FileNotFoundError when it does not
    exist.
    """
    path = Path(validate.path("path", path))
    if path.is_dir():
        raise InputError(f"{path} is a folder, not a mesh file")
    if not path.is_file():
        raise FileNotFoundError(f"no mesh file at {path}")
    suffixes = [s.lower() for s in path.suffixes]
    compression = suffixes[-1] if suffixes and suffixes[-1] in _COMPRESSION else None
    kind = (suffixes[:-1] if compression else suffixes)[-1:] or [""]
    kind = kind[0]
    if not kind:
        raise InputError(
            f"{path}: the file name has no suffix to tell its format; Mimic reads "
            ".ply and .obj, optionally compressed as .gz, .xz or .bz2"
        )
    try:
        data = path.read_bytes()
    except OSError as e:
        raise InputError(describe_os_error(e, f"reading {path}")) from e
    if compression:
        try:
            data = _COMPRESSION[compression](data)
        except (OSError, EOFError, lzma.LZMAError, zlib.error, ValueError) as e:
            raise InputError(
                f"{path}: the {compression} compression is corrupt or truncated " f"({e})"
            ) from None
    meta = _read_meta(data)
    colours = uv = None
    try:
        if kind == ".ply":
            vertices, polygons, colours = _read_ply(data, None if compression else path)
        elif kind == ".obj":
            vertices, polygons, uv = _parsed("the OBJ file", _read_obj, data)
        else:
            vertices, polygons = _read_with_meshio(path, kind)
    except InputError as e:
        raise InputError(f"{path.name}: {e}") from None
    if len(vertices) == 0:
        raise InputError(f"{path.name}: the mesh is empty (no vertices)")
    try:
        faces = triangulate(polygons, vertices)
        corner_uv = None if uv is None else _triangle_uvs(polygons, faces, *uv)
        return Mesh(vertices, faces, meta, colours, corner_uv)
    except InputError as e:
        raise InputError(f"{path.name}: {e}") from None


def _triangle_uvs(polygons, triangles, texcoords, polygon_uvs) -> np.ndarray:
    """(F,3,2): each triangle corner's texture coordinates, taken from the corner of the
    polygon it came from (triangulate keeps the polygons' order, len(p) - 2 triangles each)."""
    corners, uv_ids = _padded(polygons), _padded(polygon_uvs)
    sizes = (corners >= 0).sum(axis=1)
    of_polygon = np.repeat(np.arange(len(corners)), sizes - 2)
    tri = np.asarray(triangles, np.int64)
    # Where each triangle corner sits in its polygon: the first corner with its vertex.
    at = (corners[of_polygon][:, None, :] == tri[:, :, None]).argmax(axis=2)
    out = uv_ids[of_polygon[:, None], at]
    if out.size and (out.min() < 0 or out.max() >= len(texcoords)):
        raise InputError(f"a face refers to texture coordinate {out.max() + 1}, outside the file's")
    return texcoords[out]


def _padded(polygons) -> np.ndarray:
    """(P,K) int64 from polygons of up to K corners, padded with -1."""
    if isinstance(polygons, np.ndarray):
        return polygons.astype(np.int64, copy=False)
    sizes = np.fromiter((len(p) for p in polygons), np.int64, len(polygons))
    out = np.full((len(polygons), int(sizes.max(initial=0))), -1, np.int64)
    if len(polygons):
        out[np.arange(out.shape[1]) < sizes[:, None]] = np.concatenate(polygons)
    return out


_META_TAG = "mimic:"


def _read_meta(data: bytes) -> dict:
    """`key=value` pairs from the "mimic:" comment lines at the top of a PLY or OBJ file."""
    head = data[:4096].decode("ascii", "replace")
    meta = {}
    for line in head.splitlines():
        if line.startswith("comment "):  # PLY
            text = line[len("comment ") :]
        elif line.startswith("#"):  # OBJ
            text = line[1:].strip()
        else:
            text = ""
        if text.startswith(_META_TAG):
            for pair in text[len(_META_TAG) :].split():
                key, _, value = pair.partition("=")
                meta[key] = int(value) if value.isdigit() else value
        if line.startswith("end_header"):
            break
    return meta


def _meta_lines(mesh: Mesh) -> list[str]:
    if not mesh.meta:
        return []
    return [
        _META_TAG + " " + " ".join(f"{k}={v}" for k, v in mesh.meta.items() if " " not in str(v))
    ]


def write_mesh(path: str | os.PathLike, mesh: Mesh) -> None:
    """Writes binary little-endian PLY (float64 vertices) or OBJ, chosen by the suffix,
    atomically (see outputs.write_atomic)."""
    path = Path(validate.path("path", path))
    validate.instance("mesh", mesh, Mesh)
    kind = path.suffix.lower()
    if kind not in _WRITERS:
        raise InputError(
            f"{path.name}: can write .ply or .obj, not {kind or 'a file without suffix'}"
        )
    write_atomic(path, _WRITERS[kind][0](mesh))


def keeps_uv(path: str | os.PathLike) -> bool:
    """Whether write_mesh keeps a Mesh's texture coordinates in a file of this name."""
    writer = _WRITERS.get(Path(path).suffix.lower())
    return writer is not None and writer[1]


def triangulate(polygons: list[np.ndarray] | np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """(F,3) triangles from polygons: triangles pass through, quads are split along their shorter
    diagonal, larger polygons are fanned from their first corner."""
    if isinstance(polygons, np.ndarray):
        if polygons.size == 0:
            return np.zeros((0, 3), np.int32)
        if polygons.ndim == 2 and polygons.shape[1] == 3:
            return polygons
        if polygons.ndim == 2 and polygons.shape[1] == 4:
            return _split_quads(polygons, vertices)
        polygons = list(polygons)
    sizes = np.fromiter((len(p) for p in polygons), np.int64, len(polygons))
    if sizes.size and sizes.min() < 3:
        raise InputError(f"a face has {int(sizes.min())} corners; faces need at least 3")
    if sizes.size and np.all(sizes == 3):
        return np.asarray(polygons, np.int64).reshape(-1, 3)
    quads = [p for p in polygons if len(p) == 4]
    split = _split_quads(np.asarray(quads, np.int64).reshape(-1, 4), vertices).reshape(-1, 2, 3)
    out, q = [], 0
    for p in polygons:  # keep the file's face order
        if len(p) == 3:
            out.append(p)
        elif len(p) == 4:
            out.extend(split[q])
            q += 1
        else:
            out.extend([p[0], p[k], p[k + 1]] for k in range(1, len(p) - 1))
    return np.asarray(out, np.int64).reshape(-1, 3)


def _split_quads(q: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    v = np.asarray(vertices, np.float64)
    if len(q) == 0:
        return np.zeros((0, 3), np.int64)
    if q.min() < 0 or q.max() >= len(v):
        raise InputError(
            f"a face refers to vertex {q.max() if q.max() >= len(v) else q.min()}, "
            f"outside [0, {len(v)})"
        )
    d02 = np.linalg.norm(v[q[:, 0]] - v[q[:, 2]], axis=1)
    d13 = np.linalg.norm(v[q[:, 1]] - v[q[:, 3]], axis=1)
    use02 = d02 <= d13
    a = np.where(use02[:, None], q[:, [0, 1, 2]], q[:, [0, 1, 3]])
    b = np.where(use02[:, None], q[:, [0, 2, 3]], q[:, [1, 2, 3]])
    return np.stack([a, b], axis=1).reshape(-1, 3)


# ---------------------------------------------------------------------------------------------
# PLY


_ADDON = Path(__file__).resolve().parent.parent


def _plyfile():
    """plyfile: the interpreter's own (Blender 4.2+ installs the bundled wheel), else the copy
    the build unpacked into the add-on's site/ (third_party/README.md)."""
    try:
        import plyfile
    except ImportError:
        site = _ADDON / "site"
        if not (site / "plyfile.py").is_file():
            raise InputError(
                "reading PLY needs plyfile, which is neither installed nor bundled with Mimic "
                "(rebuild the add-on: tools/build)"
            ) from None
        sys.path.append(str(site))
        import plyfile
    return plyfile


@contextmanager
def _on_disk(data: bytes, path: Path | None):
    """Where plyfile can map `data` from: `path` itself, or a temporary copy; or, when no copy
    can be written (a full disk), the bytes themselves, which plyfile reads row by row."""
    if path is not None:
        yield str(path)
        return
    with tempfile.NamedTemporaryFile(suffix=".ply") as f:
        try:
            f.write(data)
            f.flush()
        except OSError:
            yield io.BytesIO(data)
            return
        yield f.name


_FACE_LISTS = ("vertex_indices", "vertex_index")


def _read_ply(data: bytes, path: Path | None):
    """(vertices, polygons, colours) of a PLY file's bytes; `path` is the file when it holds
    exactly these bytes (not compressed)."""
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise InputError("not a PLY file (no 'ply' magic or no 'end_header')")
    header = data[:end].decode("ascii", "replace")
    plyfile = _plyfile()
    # Triangles: a list of three after its count, which plyfile maps as one (F,3) block.
    lists = {"face": {n: 3 for n in _FACE_LISTS if f" {n}" in header}}
    with _on_disk(data, path) as disk:
        try:
            try:
                ply = plyfile.PlyData.read(disk, known_list_len=lists)
            except plyfile.PlyElementParseError as e:
                if e.message != "unexpected list length":
                    raise
                if not isinstance(disk, str):
                    disk.seek(0)
                ply = plyfile.PlyData.read(disk, mmap=False)  # polygons of other sizes
            return _ply_arrays(ply)
        except plyfile.PlyElementParseError as e:
            where = f"the {e.element.name} element" if e.element is not None else "the body"
            if e.message == "early end-of-file":
                raise InputError(f"the file ends inside {where}: it is truncated") from None
            raise InputError(f"{where} cannot be read ({e.message})") from None
        except plyfile.PlyHeaderParseError as e:
            raise InputError(f"the PLY header cannot be read ({e.message})") from None
        except (ValueError, TypeError) as e:
            raise InputError(f"the PLY file cannot be read ({e})") from None


def _ply_arrays(ply):
    names = [e.name for e in ply.elements]
    if "vertex" not in names:
        raise InputError("the file has no vertex element")
    vert = ply["vertex"].data
    fields = vert.dtype.names or ()
    missing = [c for c in "xyz" if c not in fields]
    if missing:
        raise InputError(f"the vertex element has no {', '.join(missing)} property")
    vertices = np.stack([np.asarray(vert[c], np.float64) for c in "xyz"], axis=1)
    colours = None
    if all(c in fields for c in ("red", "green", "blue")):
        rgb = np.stack([np.asarray(vert[c]) for c in ("red", "green", "blue")], axis=1)
        if rgb.dtype.kind == "f":
            colours = np.clip(np.rint(rgb * 255.0), 0, 255).astype(np.uint8)
        else:
            colours = rgb.astype(np.uint8)  # a signed char holds the same byte
    polygons: list | np.ndarray = np.zeros((0, 3), np.int64)
    if "face" in names:
        face = ply["face"].data
        key = next((n for n in _FACE_LISTS if n in (face.dtype.names or ())), None)
        if key is None:
            raise InputError("the face element has no vertex_indices list")
        column = face[key]
        if column.dtype == object:  # lists of any length
            polygons = [np.asarray(f, np.int64) for f in column]
        elif len(face):  # triangles, mapped as one block
            polygons = np.asarray(column, np.int64).reshape(len(face), -1)
    return vertices, polygons, colours


def _parsed(what: str, parse, *args):
    """parse(*args), with the ValueError or IndexError that a malformed text line raises in
    Python's number parsing turned into an InputError that says where."""
    try:
        return parse(*args)
    except InputError:
        raise
    except (ValueError, IndexError) as e:
        raise InputError(f"{what} has a line that cannot be read ({e})") from None


def _ply_bytes(mesh: Mesh) -> bytes:
    colour = mesh.colours is not None
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment written by Mimic\n"
        + "".join(f"comment {line}\n" for line in _meta_lines(mesh))
        + f"element vertex {mesh.num_vertices}\n"
        "property double x\nproperty double y\nproperty double z\n"
        + ("property uchar red\nproperty uchar green\nproperty uchar blue\n" if colour else "")
        + f"element face {mesh.num_faces}\n"
        "property list uchar int vertex_indices\nend_header\n"
    ).encode("ascii")
    vert = np.zeros(
        mesh.num_vertices, [("p", "<f8", (3,))] + ([("c", "u1", (3,))] if colour else [])
    )
    vert["p"] = mesh.vertices
    if colour:
        vert["c"] = mesh.colours
    rec = np.zeros(mesh.num_faces, dtype=[("n", "u1"), ("i", "<i4", (3,))])
    rec["n"] = 3
    rec["i"] = mesh.faces
    return header + vert.tobytes() + rec.tobytes()


# ---------------------------------------------------------------------------------------------
# OBJ


def _read_obj(data: bytes):
    """(vertices, polygons, uv): uv is (texture coordinates, each polygon's coordinate ids) when
    every face gives them, else None."""
    lines = data.decode("utf-8", "replace").splitlines()
    uniform = _read_uniform_obj(lines)
    if uniform is not None:
        return uniform
    verts: list[list[str]] = []
    texcoords: list[list[str]] = []
    polygons: list[list[int]] = []
    polygon_uvs: list[list[int]] = []
    for line in lines:
        if line.startswith("v "):
            verts.append(line.split()[1:4])
        elif line.startswith("vt "):
            texcoords.append(line.split()[1:3])
        elif line.startswith("f "):
            n, m = len(verts), len(texcoords)
            face, uvs = [], []
            for tok in line.split()[1:]:
                parts = tok.split("/")
                i = int(parts[0])
                face.append(i - 1 if i > 0 else n + i)
                if len(parts) > 1 and parts[1]:
                    j = int(parts[1])
                    uvs.append(j - 1 if j > 0 else m + j)
            polygons.append(face)
            polygon_uvs.append(uvs if len(uvs) == len(face) else None)
    try:
        vertices = np.array(verts, np.float64).reshape(-1, 3)
    except ValueError:
        raise InputError("a 'v' line has fewer than 3 numbers") from None
    uv = None
    if texcoords and polygons and all(u is not None for u in polygon_uvs):
        try:
            uv = (np.array(texcoords, np.float64).reshape(-1, 2), polygon_uvs)
        except ValueError:
            raise InputError("a 'vt' line has fewer than 2 numbers") from None
    return vertices, polygons, uv


def _read_uniform_obj(lines: list[str]):
    """_read_obj's answer read by NumPy in one pass per kind of line, for the common file whose
    `v` lines hold 3 numbers, `vt` lines 2, and whose faces all have one number of corners, one
    layout (v, v/vt or v/vt/vn) and indices counted from the file's start; None for any other
    file, which _read_obj reads line by line."""
    v = [line[2:] for line in lines if line.startswith("v ")]
    vt = [line[3:] for line in lines if line.startswith("vt ")]
    f = [line[2:].strip() for line in lines if line.startswith("f ")]
    if not v or not f:
        return None
    first = f[0].split()
    k, slashes = len(first), first[0].count("/")
    text = " ".join(f)
    if (
        k < 3
        or slashes > 2
        or "//" in text
        or "\t" in text
        or text.count("/") != len(f) * k * slashes
        or any(line.count(" ") != k - 1 for line in f)
        # (with the counts above, no corner having more slashes means every one has as many)
        or re.search("/" + "[^ /]*/" * slashes, text)
    ):
        return None
    with warnings.catch_warnings():
        # NumPy warns (and is to raise) where text is left unread: the line-by-line reader
        # then says what is wrong with the file.
        warnings.simplefilter("error", DeprecationWarning)
        try:
            vertices = np.fromstring(" ".join(v), np.float64, sep=" ")
            texcoords = np.fromstring(" ".join(vt), np.float64, sep=" ")
            ids = np.fromstring(text.replace("/", " "), np.int64, sep=" ")
        except (DeprecationWarning, ValueError):
            return None
    if vertices.size != 3 * len(v) or texcoords.size != 2 * len(vt):
        return None
    if ids.size != len(f) * k * (slashes + 1) or ids.min() < 1:
        return None
    ids = ids.reshape(len(f), k, slashes + 1) - 1
    uv = None
    if slashes >= 1 and len(vt):
        uv = (texcoords.reshape(-1, 2), ids[:, :, 1])
    return vertices.reshape(-1, 3), ids[:, :, 0], uv


def _obj_bytes(mesh: Mesh) -> bytes:
    out = io.StringIO()
    out.write("# written by Mimic\n")
    for line in _meta_lines(mesh):
        out.write(f"# {line}\n")
    np.savetxt(out, mesh.vertices, fmt="v %.6f %.6f %.6f")
    if mesh.corner_uv is None:
        np.savetxt(out, mesh.faces + 1, fmt="f %d %d %d")
    else:
        texcoords, ids = np.unique(
            mesh.corner_uv.reshape(-1, 2).round(6), axis=0, return_inverse=True
        )
        np.savetxt(out, texcoords, fmt="vt %.6f %.6f")
        corners = np.stack([mesh.faces + 1, ids.reshape(-1, 3) + 1], axis=2).reshape(-1, 6)
        np.savetxt(out, corners, fmt="f %d/%d %d/%d %d/%d")
    return out.getvalue().encode("ascii")


def _read_with_meshio(path: Path, kind: str):
    try:
        import meshio  # optional: STL, OFF and the rest
    except ImportError:
        raise InputError(
            f"can read .ply and .obj; {kind or 'no suffix'} needs meshio, which is not installed"
        ) from None
    m = meshio.read(path)
    polys = [c.data for c in m.cells if c.type in ("triangle", "quad", "polygon")]
    return np.asarray(m.points, np.float64)[:, :3], (np.concatenate(polys) if polys else [])


#: What write_mesh writes for each suffix, and whether that format keeps texture coordinates.
_WRITERS = {".ply": (_ply_bytes, False), ".obj": (_obj_bytes, True)}
