"""Reading and writing triangle meshes: PLY (ASCII and binary) and OBJ, optionally compressed
(.gz, .xz, .bz2). Other formats go through meshio when it is installed.

Polygons are triangulated on reading (quads along their shorter diagonal), so every mesh in the
pipeline is a triangle mesh with float64 vertices and int32 faces.
"""

from __future__ import annotations

import bz2
import gzip
import io
import lzma
import os
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import validate
from .errors import InputError, describe_os_error
from .outputs import write_atomic

_COMPRESSION = {".gz": gzip.decompress, ".xz": lzma.decompress, ".bz2": bz2.decompress}
_PLY_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}


@dataclass
class Mesh:
    """A triangle mesh. ``vertices`` (N,3) float64; ``faces`` (F,3) int32, possibly empty for a
    point cloud. ``meta`` holds what Mimic records in the files it writes (the template and the
    subdivision level of a fitted head), and reads back."""

    vertices: np.ndarray
    faces: np.ndarray
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.vertices = validate.points("vertices", self.vertices)
        faces = np.asarray(self.faces)
        if faces.size == 0:
            self.faces = np.zeros((0, 3), np.int32)
        else:
            self.faces = validate.triangles("faces", faces, len(self.vertices))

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
    try:
        if kind == ".ply":
            vertices, polygons = _read_ply(data)
        elif kind == ".obj":
            vertices, polygons = _parsed("the OBJ file", _read_obj, data)
        else:
            vertices, polygons = _read_with_meshio(path, kind)
    except InputError as e:
        raise InputError(f"{path.name}: {e}") from None
    if len(vertices) == 0:
        raise InputError(f"{path.name}: the mesh is empty (no vertices)")
    try:
        return Mesh(vertices, triangulate(polygons, vertices), meta)
    except InputError as e:
        raise InputError(f"{path.name}: {e}") from None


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
    if kind == ".ply":
        payload = _ply_bytes(mesh)
    elif kind == ".obj":
        payload = _obj_bytes(mesh)
    else:
        raise InputError(
            f"{path.name}: can write .ply or .obj, not {kind or 'a file without suffix'}"
        )
    write_atomic(path, payload)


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


def _read_ply(data: bytes):
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise InputError("not a PLY file (no 'ply' magic or no 'end_header')")
    body = end + len(b"end_header")
    while body < len(data) and data[body : body + 1] in (b"\r", b" "):
        body += 1
    if data[body : body + 1] == b"\n":
        body += 1
    fmt = None
    elements: list[tuple[str, int, list]] = []
    for line in data[:end].decode("ascii", "replace").splitlines():
        tok = line.split()
        if not tok or tok[0] in ("ply", "comment", "obj_info"):
            continue
        if tok[0] == "format":
            fmt = tok[1]
        elif tok[0] == "element":
            if len(tok) < 3 or not tok[2].isdigit():
                raise InputError(f"a header line {line.strip()!r} has no element count")
            elements.append((tok[1], int(tok[2]), []))
        elif tok[0] == "property":
            if not elements:
                raise InputError("a property comes before any element")
            if tok[1] == "list":
                elements[-1][2].append((tok[4], "list", _ply_type(tok[2]), _ply_type(tok[3])))
            else:
                elements[-1][2].append((tok[2], "scalar", _ply_type(tok[1]), None))
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise InputError(f"unsupported PLY format {fmt!r}")
    if fmt == "ascii":
        return _parsed("the ASCII PLY body", _read_ply_ascii, data[body:], elements)
    order = "<" if fmt == "binary_little_endian" else ">"
    return _read_ply_binary(memoryview(data)[body:], elements, order)


def _parsed(what: str, parse, *args):
    """parse(*args), with the ValueError or IndexError that a malformed text line raises in
    Python's number parsing turned into an InputError that says where."""
    try:
        return parse(*args)
    except InputError:
        raise
    except (ValueError, IndexError) as e:
        raise InputError(f"{what} has a line that cannot be read ({e})") from None


def _ply_type(name: str) -> str:
    if name not in _PLY_TYPES:
        raise InputError(f"unknown PLY property type {name!r}")
    return _PLY_TYPES[name]


def _xyz(element_props: list, fields) -> np.ndarray:
    names = [p[0] for p in element_props]
    missing = [c for c in "xyz" if c not in names]
    if missing:
        raise InputError(f"the vertex element has no {', '.join(missing)} property")
    return np.stack([np.asarray(fields(c), np.float64) for c in "xyz"], axis=1)


def _face_list_name(props: list) -> str:
    for name, kind, _, _ in props:
        if kind == "list" and name in ("vertex_indices", "vertex_index"):
            return name
    raise InputError("the face element has no vertex_indices list")


def _read_ply_binary(buf: memoryview, elements, order: str):
    vertices = np.zeros((0, 3))
    polygons: list | np.ndarray = np.zeros((0, 3), np.int64)
    at = 0
    for name, count, props in elements:
        if all(kind == "scalar" for _, kind, _, _ in props):
            dtype = np.dtype([(p[0], order + p[2]) for p in props])
            if at + dtype.itemsize * count > len(buf):
                raise InputError(f"the file ends inside the {name} element")
            rec = np.frombuffer(buf, dtype, count, at)
            at += dtype.itemsize * count
            if name == "vertex":
                vertices = _xyz(props, lambda c, rec=rec: rec[c])
            continue
        # An element with lists: first try "every list has the same length", then walk it.
        fixed = _fixed_list_records(buf, at, count, props, order)
        if fixed is not None:
            rec, size = fixed
            at += size
            if name == "face":
                polygons = rec[_face_list_name(props)].astype(np.int64)
            continue
        rows, at = _walk_records(buf, at, count, props, order)
        if name == "face":
            key = _face_list_name(props)
            polygons = [r[key] for r in rows]
    return vertices, polygons


def _fixed_list_records(buf, at, count, props, order):
    if count == 0:
        return np.zeros(
            0, np.dtype([(p[0], "i4", (3,)) if p[1] == "list" else (p[0], "i4") for p in props])
        ), 0
    fields, offset = [], at
    for name, kind, t, it in props:
        if kind == "scalar":
            fields.append((name, order + t))
            offset += np.dtype(t).itemsize
        else:
            if offset + np.dtype(t).itemsize > len(buf):
                return None
            n = int(np.frombuffer(buf, order + t, 1, offset)[0])
            if n < 0:
                return None
            fields.append((name + "__n", order + t))
            fields.append((name, order + it, (n,)) if n > 0 else (name, order + it, (0,)))
            offset += np.dtype(t).itemsize + n * np.dtype(it).itemsize
    dtype = np.dtype(fields)
    if at + dtype.itemsize * count > len(buf):
        return None
    rec = np.frombuffer(buf, dtype, count, at)
    for name, kind, _, _ in props:
        if kind == "list" and not np.all(rec[name + "__n"] == rec[name].shape[1]):
            return None
    return rec, dtype.itemsize * count


def _walk_records(buf, at, count, props, order):
    rows = []

    def take(dtype, n):
        nonlocal at
        size = np.dtype(dtype).itemsize * n
        if n < 0 or at + size > len(buf):
            raise InputError(
                "the file ends inside an element (truncated?)"
                if n >= 0
                else f"a list has a negative length ({n})"
            )
        out = np.frombuffer(buf, dtype, n, at)
        at += size
        return out

    for _ in range(count):
        row = {}
        for name, kind, t, it in props:
            if kind == "scalar":
                row[name] = take(order + t, 1)[0]
            else:
                n = int(take(order + t, 1)[0])
                row[name] = take(order + it, n).astype(np.int64)
        rows.append(row)
    return rows, at


def _read_ply_ascii(body: bytes, elements):
    lines = body.decode("ascii", "replace").splitlines()
    vertices = np.zeros((0, 3))
    polygons: list = []
    row = 0
    for name, count, props in elements:
        chunk = lines[row : row + count]
        if len(chunk) < count:
            raise InputError(f"the file ends inside the {name} element")
        row += count
        if name == "vertex":
            names = [p[0] for p in props]
            table = np.array([ln.split()[: len(names)] for ln in chunk], np.float64).reshape(
                count, -1
            )
            vertices = _xyz(props, lambda c, t=table, n=names: t[:, n.index(c)])
        elif name == "face":
            key = _face_list_name(props)
            for ln in chunk:
                tok = ln.split()
                at = 0
                for pname, kind, _, _ in props:
                    if kind == "scalar":
                        at += 1
                        continue
                    n = int(tok[at])
                    if pname == key:
                        polygons.append(np.array(tok[at + 1 : at + 1 + n], np.int64))
                    at += 1 + n
    return vertices, polygons


def _ply_bytes(mesh: Mesh) -> bytes:
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment written by Mimic\n"
        + "".join(f"comment {line}\n" for line in _meta_lines(mesh))
        + f"element vertex {mesh.num_vertices}\n"
        "property double x\nproperty double y\nproperty double z\n"
        f"element face {mesh.num_faces}\n"
        "property list uchar int vertex_indices\nend_header\n"
    ).encode("ascii")
    rec = np.zeros(mesh.num_faces, dtype=[("n", "u1"), ("i", "<i4", (3,))])
    rec["n"] = 3
    rec["i"] = mesh.faces
    return header + mesh.vertices.astype("<f8").tobytes() + rec.tobytes()


# ---------------------------------------------------------------------------------------------
# OBJ


def _read_obj(data: bytes):
    verts: list[list[str]] = []
    polygons: list[list[int]] = []
    for line in data.decode("utf-8", "replace").splitlines():
        if line.startswith("v "):
            verts.append(line.split()[1:4])
        elif line.startswith("f "):
            n = len(verts)
            face = []
            for tok in line.split()[1:]:
                i = int(tok.split("/", 1)[0])
                face.append(i - 1 if i > 0 else n + i)
            polygons.append(face)
    try:
        vertices = np.array(verts, np.float64).reshape(-1, 3)
    except ValueError:
        raise InputError("a 'v' line has fewer than 3 numbers") from None
    return vertices, polygons


def _obj_bytes(mesh: Mesh) -> bytes:
    out = io.StringIO()
    out.write("# written by Mimic\n")
    for line in _meta_lines(mesh):
        out.write(f"# {line}\n")
    np.savetxt(out, mesh.vertices, fmt="v %.6f %.6f %.6f")
    np.savetxt(out, mesh.faces + 1, fmt="f %d %d %d")
    return out.getvalue().encode("ascii")


def _read_with_meshio(path: Path, kind: str):
    try:
        import meshio  # optional: STL, OFF and the rest
    except ImportError:
        raise InputError(
            f"can read .ply and .obj; {kind or 'no suffix'} needs meshio, which is not " "installed"
        ) from None
    m = meshio.read(path)
    polys = [c.data for c in m.cells if c.type in ("triangle", "quad", "polygon")]
    return np.asarray(m.points, np.float64)[:, :3], (np.concatenate(polys) if polys else [])
