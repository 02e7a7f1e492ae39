"""The generic head every scan is fitted to, read from a template JSON file.

A template is a folder with ``template.json`` and a mesh file::

    {"format": "mimic-template", "version": 1, "name": "ict_skin", "units": "mm",
     "up": "+Y", "front": "+Z", "mesh": "head.obj",
     "landmarks": [{"name": "ibug68_00", "vertex": 1225},
                   {"name": "chin", "triangle": 812, "barycentric": [0.2, 0.3, 0.5]}],
     "landmark_sets": {"ibug68": ["ibug68_00", ...]},
     "regions": {"face": {"ranges": [[0, 9409]]}, "nose": {"vertices": [1, 2, 3]}}}

Landmarks sit on a vertex or at barycentric coordinates on a triangle of the (triangulated) mesh.
Regions are vertex sets, given as half-open index ranges or as explicit vertex lists.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from . import validate
from ._native import core
from .errors import InputError
from .landmarks import UNITS_TO_MM, canonical_units
from .mesh_io import read_mesh
from .morphable import load_model

TEMPLATES_DIR = Path(__file__).resolve().parent.parent / "templates"
DEFAULT_TEMPLATE = "ict_skin"


@dataclass(eq=False)
class Template:
    """A generic head in template space (mm, +Y up, face toward +Z).

    ``landmark_corners`` (L,3) vertex ids and ``landmark_weights`` (L,3) barycentric weights place
    each landmark on the surface, so landmarks follow any deformation of the mesh.
    """

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    landmark_names: list[str]
    landmark_corners: np.ndarray
    landmark_weights: np.ndarray
    regions: dict[str, np.ndarray] = field(default_factory=dict)
    landmark_sets: dict[str, list[str]] = field(default_factory=dict)
    landmark_info: dict[str, dict] = field(default_factory=dict)
    path: Path | None = None
    #: (N,) for each vertex its mirror partner across the midline, or None if the template has none
    mirror: np.ndarray | None = None
    region_info: dict[str, str] = field(default_factory=dict)
    #: The template's morphable model file (identity and expression offsets from its vertices),
    #: if it has one: see morphable.py.
    model_path: Path | None = None
    #: (F,3,2) texture coordinates per corner of each face (its mesh file's UV layout), or None
    corner_uv: np.ndarray | None = None

    def __post_init__(self):
        self.vertices = validate.points("template vertices", self.vertices, min_rows=4)
        self.faces = validate.triangles("template faces", self.faces, len(self.vertices))
        self.landmark_names = validate.names("template landmark names", self.landmark_names)
        n = len(self.landmark_names)
        self.landmark_corners = np.asarray(self.landmark_corners, np.int64).reshape(n, 3)
        self.landmark_weights = np.asarray(self.landmark_weights, np.float64).reshape(n, 3)
        if n and (
            self.landmark_corners.min() < 0 or self.landmark_corners.max() >= len(self.vertices)
        ):
            raise InputError(
                f"template {self.name}: a landmark refers to a vertex outside the mesh"
            )
        for region, m in self.regions.items():
            self.regions[region] = validate.mask(f"region {region!r}", m, len(self.vertices))
        if self.mirror is not None:
            m = np.asarray(self.mirror, np.int64)
            if m.shape != (len(self.vertices),) or m.min() < 0 or m.max() >= len(self.vertices):
                raise InputError(
                    f"template {self.name}: the mirror map needs one vertex index per vertex"
                )
            if not np.array_equal(m[m], np.arange(len(m))):
                raise InputError(
                    f"template {self.name}: the mirror map is not an involution "
                    "(mirror[mirror[i]] != i)"
                )
            self.mirror = m
        if self.corner_uv is not None:
            self.corner_uv = validate.corner_uv(
                f"template {self.name}'s texture coordinates", self.corner_uv, len(self.faces)
            )
        self._levels: dict[int, TemplateLevel] = {}
        #: per level, what the copies of Template.with_shape share (see TemplateLevel)
        self._shared_levels: dict[int, dict] = {}
        self._model = None
        self._icp = [None]  # a list, so that with_shape's copies share one
        self._edges = [None]  # the number of edges, counted once (shared the same way)
        #: the template whose shape the shared parts are measured on (with_shape's copies keep
        #: their original's)
        self._origin = self

    @property
    def num_vertices(self) -> int:
        return len(self.vertices)

    @property
    def landmark_partners(self) -> dict[str, str]:
        """Each landmark's partner across the midline (by the mirror map of its vertices), for
        the landmarks that have one; a landmark on the midline is its own and is left out."""
        if self.mirror is None:
            return {}
        key = {
            tuple(sorted(c.tolist())): n
            for n, c, w in zip(self.landmark_names, self.landmark_corners, self.landmark_weights)
            if np.all(w == [1.0, 0.0, 0.0])
        }
        partners = {}
        for corners, name in key.items():
            other = key.get(tuple(sorted(self.mirror[list(corners)].tolist())))
            if other is not None and other != name:
                partners[name] = other
        return partners

    def landmark_positions(self, names=None, vertices=None) -> np.ndarray:
        """(L,3) positions of the named landmarks (all by default) on `vertices` (the template's
        own by default, or a deformed copy with the same topology)."""
        v = self.vertices if vertices is None else vertices
        rows = self.landmark_rows(self.landmark_names if names is None else names)
        return np.einsum("lk,lkd->ld", self.landmark_weights[rows], v[self.landmark_corners[rows]])

    def landmark_rows(self, names) -> np.ndarray:
        index = {n: i for i, n in enumerate(self.landmark_names)}
        unknown = [n for n in names if n not in index]
        if unknown:
            raise InputError(f"template {self.name} has no landmarks named {', '.join(unknown)}")
        return np.array([index[n] for n in names], np.int64)

    def landmark_constraints(self, targets, exclude=()):
        """(corners, weights, positions) of this template's landmarks named in `targets`
        (Landmarks in template space), less those in `exclude`: the core's soft landmark terms."""
        names = [n for n in targets.names if n not in set(exclude)]
        rows = self.landmark_rows(names)
        return (
            np.ascontiguousarray(self.landmark_corners[rows], np.int32),
            np.ascontiguousarray(self.landmark_weights[rows]),
            targets.subset(names).positions,
        )

    def morphable_model(self):
        """The template's MorphableModel (loaded once), or a clear error if it has none."""
        if self.model_path is None:
            raise InputError(
                f"template {self.name} has no morphable model: fit it with the "
                "nicp method (--method nicp), which needs none"
            )
        if self._model is None:
            self._model = load_model(self.model_path, self.vertices, self.name)
        return self._model

    def vertex_counts(self, levels: int | None = None) -> list[int]:
        """How many vertices the template has at levels 0, 1, ...: Loop refinement adds one
        vertex per edge, makes two edges of each and three inside each triangle, and four
        triangles of each. Counted, not refined, so a head of the wrong size is told apart
        without building the stencils."""
        levels = MAX_LEVEL + 1 if levels is None else levels
        if self._edges[0] is None:
            e = np.sort(self.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
            self._edges[0] = len(np.unique(e, axis=0))
        v, edges, f = self.num_vertices, self._edges[0], len(self.faces)
        counts = []
        for _ in range(levels):
            counts.append(v)
            v, edges, f = v + edges, 2 * edges + 3 * f, 4 * f
        return counts

    def at(self, level: int) -> TemplateLevel:
        """The template refined `level` (0-3) times, made once: see TemplateLevel."""
        level = validate.integer("subdivisions", level, low=0, high=MAX_LEVEL)
        if level not in self._levels:
            shared = self._shared_levels.setdefault(level, {})
            self._levels[level] = TemplateLevel(self, level, shared)
        return self._levels[level]

    def with_shape(self, vertices: np.ndarray, name: str | None = None) -> Template:
        """The same template (topology, landmarks, regions, mirror map) in another shape, such as
        a person's fitted neutral, to fit that person's expressions from. What depends on the
        topology alone (stencils, connectivity, regions, the fitted region, the mirror map) is
        shared with this template; the rest shapes are the new shape's own."""
        v = validate.points("vertices", vertices, rows=self.num_vertices)
        other = Template(
            name or self.name,
            v,
            self.faces,
            list(self.landmark_names),
            self.landmark_corners,
            self.landmark_weights,
            dict(self.regions),
            dict(self.landmark_sets),
            dict(self.landmark_info),
            self.path,
            self.mirror,
            dict(self.region_info),
            corner_uv=self.corner_uv,
        )
        # (model_path stays None: a model is of one shape.) The fitted region comes from the
        # generic head, not the person's shape.
        if "fitted" not in self.regions:
            other.regions["fitted"] = self.at(0).fitted
        other._shared_levels = self._shared_levels
        other._icp = self._icp
        other._edges = self._edges
        other._origin = self._origin
        return other

    def nonrigid_icp(self):
        """The native NonrigidIcp of this topology (its smoothness operators built once)."""
        if self._icp[0] is None:
            self._icp[0] = core.NonrigidIcp(self.num_vertices, self.faces)
        return self._icp[0]


#: The finest subdivision level a template is refined to.
MAX_LEVEL = 3


class TemplateLevel:
    """A template refined `level` times, with everything a fit, a clone or an analysis at that
    level needs, each built on first use and kept: the Loop stencils and refined faces, the
    connectivity, the rest shape (the template's own vertices refined, what a fold is measured
    against), the regions and the fitted region, the mirror map and harmonic extensions.

    Level 0 is the template itself. What depends on the topology alone is shared by the copies
    that Template.with_shape makes, and what is measured on a shape (the mirror map, the bands of
    the extensions) is measured on the generic head they were made from; the rest shape is each
    shape's own. Building is not locked:
    one thread prepares a level (prepare()) while another waits for it before using it."""

    def __init__(self, template: Template, level: int, shared: dict):
        self.template = template
        self.level = level
        self._shared = shared
        self._rest = None

    def _once(self, key, make):
        if key not in self._shared:
            self._shared[key] = make()
        return self._shared[key]

    @property
    def subdivision(self):
        """The native LoopSubdivision from level 0 to this level."""
        t = self.template
        return self._once(
            "subdivision", lambda: core.LoopSubdivision(t.num_vertices, t.faces, self.level)
        )

    @property
    def faces(self) -> np.ndarray:
        return self._once("faces", lambda: np.asarray(self.subdivision.refined_faces))

    @property
    def num_vertices(self) -> int:
        return int(self.subdivision.num_refined_vertices)

    @property
    def topology(self):
        """The native MeshTopology at this level."""
        return self._once("topology", lambda: core.MeshTopology(self.num_vertices, self.faces))

    @property
    def rest(self) -> np.ndarray:
        """The template's own vertices refined to this level: the reference for folds."""
        if self._rest is None:
            self._rest = np.asarray(self.subdivision.refine(self.template.vertices))
        return self._rest

    @property
    def fitted(self) -> np.ndarray:
        """The vertices that may take data from a scan: the template's "fitted" region, or, when
        the template has none, the vertices a cylindrical scanner would see on the template
        itself (see scanner_visible)."""
        t = self.template
        if "fitted" in t.regions:
            return self.region("fitted")
        if self.level == 0:
            return self._once("visible", lambda: scanner_visible(t.vertices, t.faces))
        return self._once("visible", lambda: self._refine_mask(t.at(0).fitted))

    def region(self, name: str) -> np.ndarray:
        """Boolean mask of a region at this level. A refined vertex belongs to a region when at
        least half of its linear parents do (an edge's midpoint joins when both of its ends are
        in, or when one is)."""
        t = self.template
        if name not in t.regions:
            raise InputError(
                f"template {t.name} has no region {name!r}; it has "
                f"{', '.join(sorted(t.regions)) or 'none'}"
            )
        if self.level == 0:
            return t.regions[name]
        return self._once(("region", name), lambda: self._refine_mask(t.regions[name]))

    @property
    def corner_uv(self) -> np.ndarray | None:
        """(F,3,2) texture coordinates per corner of this level's faces, or None when the
        template has none. The UV layout is refined as a mesh of its own (split at the seams),
        whose refined faces are this level's faces corner for corner, so each refined corner
        takes the linear midpoint of its parent's coordinates."""
        t = self.template
        if t.corner_uv is None:
            return None
        if self.level == 0:
            return t.corner_uv

        def make():
            uv, ids = np.unique(t.corner_uv.reshape(-1, 2), axis=0, return_inverse=True)
            layout = core.LoopSubdivision(len(uv), ids.reshape(-1, 3).astype(np.int32), self.level)
            refined = np.asarray(layout.refine_linear(uv))
            return refined[np.asarray(layout.refined_faces)]

        return self._once("corner_uv", make)

    def _refine_mask(self, mask: np.ndarray) -> np.ndarray:
        refined = self.subdivision.refine_linear(mask.astype(np.float64)[:, None])[:, 0]
        return refined >= 0.5 - 1e-12

    @property
    def mirror(self) -> np.ndarray:
        """For each vertex, its partner across the midline. Refined vertices take the vertex
        nearest to their mirrored position, which on a symmetric template is the refined vertex
        of the mirrored edge."""
        t = self.template
        if t.mirror is None:
            raise InputError(f"template {t.name} has no mirror map")
        if self.level == 0:
            return t.mirror

        def make():
            rest = t._origin.at(self.level).rest  # measured on the generic head
            idx, _ = core.KdTree(rest).nearest(rest * np.array([-1.0, 1.0, 1.0]))
            return np.asarray(idx, np.int64)

        return self._once("mirror", make)

    def extension(self, names, distance: float):
        """(core.HarmonicExtension, far mask): the band of vertices within `distance` mm of the
        region(s) `names` (along the surface of the template's own shape), to be interpolated
        harmonically between the region and the vertices beyond it (`far`)."""
        names = (names,) if isinstance(names, str) else tuple(names)
        distance = validate.scalar("distance", distance, positive=True)

        def make():
            region = np.any([self.region(n) for n in names], axis=0)
            rest = self.template._origin.at(self.level).rest  # measured on the generic head
            d = np.asarray(core.distance_from_region(self.topology, rest, region, distance))
            band = ~region & np.isfinite(d)
            return core.HarmonicExtension(self.topology, band), ~region & ~band

        return self._once(("extension", names, distance), make)

    def prepare(self) -> None:
        """Builds everything a fit at this level needs (stencils, topology, rest shape, fitted
        region). The native parts release the GIL, so a thread can do this while a fit runs."""
        _ = self.topology, self.rest, self.fitted


def scanner_visible(
    vertices: np.ndarray,
    faces: np.ndarray,
    *,
    max_angle_deg: float = 120.0,
    max_azimuth_deg: float = 110.0,
) -> np.ndarray:
    """Vertices of a head (template space: +Y up, face toward +Z) that a cylindrical scanner in
    front of it sees: within `max_azimuth_deg` of straight ahead around the vertical axis
    through the head's bounding-box centre, the horizontal ray from the vertex away from that
    axis leaves the head without hitting it again, and the surface does not face away from that
    ray by more than `max_angle_deg`. The back of the head, the inner lips, the nostrils, the
    eye sockets' inside and the hidden folds of the ears are not; they take no data when
    fitting."""
    v = validate.points("vertices", vertices)
    bvh = core.TriangleBvh(v, validate.triangles("faces", faces, len(v)))
    normals = np.asarray(core.vertex_normals(v, faces))
    centre = (v.min(axis=0) + v.max(axis=0)) / 2
    radial = v - centre
    radial[:, 1] = 0.0
    length = np.linalg.norm(radial, axis=1, keepdims=True)
    radial = np.divide(radial, length, out=np.zeros_like(radial), where=length > 0)
    escapes = np.asarray(bvh.ray_cast(v + 0.05 * normals, radial).triangle) < 0
    facing = (normals * radial).sum(axis=1) > np.cos(np.radians(max_angle_deg))
    azimuth = np.degrees(np.abs(np.arctan2(radial[:, 0], radial[:, 2])))
    return escapes & facing & (azimuth <= max_azimuth_deg) & (length[:, 0] > 0)


def template_of(
    recorded: dict, template: Template | None = None, default: str = DEFAULT_TEMPLATE
) -> Template:
    """The one template some fitted heads were made with. `recorded` maps each head's name to
    the template recorded on it (None where nothing is). A clear error when they disagree with
    each other, or with `template` when one is given; `default` when nothing is recorded."""
    recorded = {name: t for name, t in recorded.items() if t}
    kinds = set(recorded.values())
    if len(kinds) > 1:
        raise InputError(
            "the heads were fitted to different templates: "
            + ", ".join(f"{n} on {t}" for n, t in recorded.items())
        )
    if template is not None and kinds and template.name not in kinds:
        raise InputError(
            f"{', '.join(recorded)} were fitted to {kinds.pop()}, not to "
            f"template {template.name}"
        )
    return template or load_template(kinds.pop() if kinds else default)


def load_template(name_or_path: str | os.PathLike = DEFAULT_TEMPLATE) -> Template:
    """Loads a shipped template by name (``"ict_skin"``) or any template by the path of its JSON
    file or folder. Loaded templates are cached: their subdivision stencils are reused."""
    validate.path("name_or_path", name_or_path)
    return _load_cached(str(_resolve(name_or_path)))


def as_template(value, name: str = "template") -> Template:
    """A Template from what a caller passed: a Template, a template's name or path, or None for
    the default one."""
    if value is None:
        return load_template()
    if isinstance(value, Template):
        return value
    if isinstance(value, (str, os.PathLike)):
        return load_template(value)
    raise InputError(
        f"`{name}` should be a Template, a template's name or path, or None; got "
        f"{type(value).__name__}"
    )


def available_templates() -> list[str]:
    return sorted(p.parent.name for p in TEMPLATES_DIR.glob("*/template.json"))


def _resolve(name_or_path) -> Path:
    p = Path(name_or_path)
    if p.is_dir():
        p = p / "template.json"
    if p.is_file():
        return p.resolve()
    shipped = TEMPLATES_DIR / str(name_or_path) / "template.json"
    if shipped.is_file():
        return shipped.resolve()
    raise InputError(
        f"no template {str(name_or_path)!r}: not a template file or folder, and not "
        f"one of the shipped templates ({', '.join(available_templates()) or 'none'})"
    )


@lru_cache(maxsize=8)
def _load_cached(path: str) -> Template:
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise InputError(f"{path}: not valid JSON ({e})") from None
    try:
        return template_from_dict(doc, path.parent, path)
    except (ValueError, KeyError, TypeError) as e:
        raise InputError(f"{path}: {e}") from None


def template_from_dict(doc: dict, folder: Path, path: Path | None = None) -> Template:
    if doc.get("format") != "mimic-template":
        raise InputError('not a Mimic template ("format" should be "mimic-template")')
    units = canonical_units(doc.get("units", "mm"))
    if units not in UNITS_TO_MM:
        raise InputError("a template must declare its units")
    mesh = read_mesh(folder / doc["mesh"])
    vertices = mesh.vertices * UNITS_TO_MM[units]
    n = len(vertices)
    names, corners, weights, info = [], [], [], {}
    for k, entry in enumerate(doc.get("landmarks", [])):
        name = entry.get("name")
        if not name:
            raise InputError(f"landmark {k} has no name")
        if "vertex" in entry:
            v = int(entry["vertex"])
            if not 0 <= v < n:
                raise InputError(f"landmark {name!r}: vertex {v} is outside [0, {n})")
            corners.append([v, v, v])
            weights.append([1.0, 0.0, 0.0])
        elif "triangle" in entry and "barycentric" in entry:
            t = int(entry["triangle"])
            if not 0 <= t < len(mesh.faces):
                raise InputError(
                    f"landmark {name!r}: triangle {t} is outside [0, {len(mesh.faces)})"
                )
            b = np.asarray(entry["barycentric"], np.float64)
            if b.shape != (3,) or not np.all(np.isfinite(b)) or abs(b.sum() - 1.0) > 1e-6:
                raise InputError(f"landmark {name!r}: barycentric should be 3 numbers summing to 1")
            corners.append(mesh.faces[t].tolist())
            weights.append(b.tolist())
        else:
            raise InputError(
                f"landmark {name!r} needs a 'vertex', or a 'triangle' and 'barycentric'"
            )
        names.append(name)
        info[name] = {k2: v2 for k2, v2 in entry.items() if k2 not in ("name",)}
    regions, region_info = {}, {}
    for region, spec in doc.get("regions", {}).items():
        region_info[region] = spec.get("description", "")
        m = np.zeros(n, bool)
        for lo, hi in spec.get("ranges", []):
            if not 0 <= lo <= hi <= n:
                raise InputError(f"region {region!r}: range [{lo}, {hi}) is outside [0, {n}]")
            m[lo:hi] = True
        idx = np.asarray(spec.get("vertices", []), np.int64)
        if idx.size and (idx.min() < 0 or idx.max() >= n):
            raise InputError(f"region {region!r}: a vertex is outside [0, {n})")
        m[idx] = True
        regions[region] = m
    sets = {k: list(v) for k, v in doc.get("landmark_sets", {}).items()}
    for set_name, members in sets.items():
        unknown = [m for m in members if m not in names]
        if unknown:
            raise InputError(
                f"landmark set {set_name!r} names unknown landmarks {', '.join(unknown)}"
            )
    model = doc.get("model")
    if model is not None and not (folder / model).is_file():
        raise InputError(f"its morphable model {model!r} is missing from {folder}")
    return Template(
        doc.get("name", folder.name),
        vertices,
        mesh.faces,
        names,
        np.asarray(corners, np.int64).reshape(-1, 3),
        np.asarray(weights, np.float64).reshape(-1, 3),
        regions,
        sets,
        info,
        path,
        doc.get("mirror"),
        region_info,
        None if model is None else folder / model,
        mesh.corner_uv,
    )


def head_corner_uv(template: Template | str | None, faces: np.ndarray) -> np.ndarray | None:
    """(F,3,2) texture coordinates for a head on `template`'s mesh (a Template, or the name a
    head's file records) at whichever level its `faces` are (level L has 4**L times the
    template's triangles), or None when the template is unknown, has no UV layout, or the faces
    are not the template's."""
    if not isinstance(template, Template):
        try:
            template = load_template(template) if template else None
        except InputError:
            return None
        if template is None:
            return None
    faces = np.asarray(faces)
    if template.corner_uv is None or faces.ndim != 2 or len(faces) % len(template.faces):
        return None
    ratio = len(faces) // len(template.faces)
    level = {4**k: k for k in range(MAX_LEVEL + 1)}.get(ratio)
    if level is None:
        return None
    at = template.at(level)
    if not np.array_equal(at.faces, faces):
        return None
    return at.corner_uv
