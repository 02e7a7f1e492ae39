"""The boundary between Blender and the pipeline: meshes in and out as numpy arrays, and the one
place where axes are converted.

Arrays move with foreach_get / foreach_set on float32 buffers (Blender's own type) and are
converted to float64 once, here.
"""

import bpy
import numpy as np

from .operators.errors import InputError

# Template space is +Y up with the face toward +Z; Blender is +Z up with the face toward -Y.
# A Y-up file imported with Blender's axis conversion has (x, y, z) -> (x, -z, y).
Y_UP_TO_Z_UP = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)


def y_up_to_z_up(points: np.ndarray) -> np.ndarray:
    return points @ Y_UP_TO_Z_UP[:3, :3].T


def z_up_to_y_up(points: np.ndarray) -> np.ndarray:
    return points @ Y_UP_TO_Z_UP[:3, :3]


def coordinates(points) -> np.ndarray:
    """(N,3) float64 from a collection with `co` (mesh vertices, a shape key's data), read as
    float32, Blender's own type."""
    co = np.empty(len(points) * 3, np.float32)
    points.foreach_get("co", co)
    return co.reshape(-1, 3).astype(np.float64)


def mesh_arrays(obj):
    """(vertices (N,3) float64 in the object's local frame, triangles (F,3) int32)."""
    if obj is None:
        raise InputError("no active object: select the scan mesh")
    if obj.type != "MESH":
        raise InputError(f"{obj.name!r} is a {obj.type.lower()}, not a mesh")
    me = obj.data
    n = len(me.vertices)
    if n == 0:
        raise InputError(f"mesh {obj.name!r} is empty (no vertices)")
    me.calc_loop_triangles()
    tris = np.empty(len(me.loop_triangles) * 3, np.int32)
    me.loop_triangles.foreach_get("vertices", tris)
    return coordinates(me.vertices), tris.reshape(-1, 3)


def new_mesh_object(
    name: str,
    vertices: np.ndarray,
    faces: np.ndarray,
    collection,
    matrix_world=None,
    corner_uv=None,
):
    """A new object with a new triangle mesh, linked to `collection`, with `corner_uv` (F,3,2)
    as its UV map when given: a layout over several UDIM tiles is packed into the unit square,
    tiles side by side, and the object records the tiles (across, up) in UV_TILES_PROPERTY, for
    the image a bake makes. Nothing is left behind if this fails."""
    me = bpy.data.meshes.new(name)
    obj = None
    try:
        faces = np.ascontiguousarray(faces, np.int32)
        me.vertices.add(len(vertices))
        me.vertices.foreach_set("co", np.ascontiguousarray(vertices, np.float32).ravel())
        me.loops.add(faces.size)
        me.loops.foreach_set("vertex_index", faces.ravel())
        me.polygons.add(len(faces))
        me.polygons.foreach_set("loop_start", np.arange(0, faces.size, 3, dtype=np.int32))
        me.polygons.foreach_set("loop_total", np.full(len(faces), 3, np.int32))
        tiles = None
        if corner_uv is not None:
            from .operators.bake import pack_tiles

            packed, tiles = pack_tiles(np.asarray(corner_uv, np.float64))
            layer = me.uv_layers.new(name=UV_MAP)
            layer.data.foreach_set("uv", np.ascontiguousarray(packed, np.float32).ravel())
        me.update(calc_edges=True)
        if me.validate(verbose=False):
            raise InputError(f"the mesh for {name!r} had invalid geometry")
        obj = bpy.data.objects.new(name, me)
        if tiles is not None:
            obj[UV_TILES_PROPERTY] = list(tiles)
        if matrix_world is not None:
            obj.matrix_world = matrix_world
        collection.objects.link(obj)
        return obj
    except Exception:
        if obj is not None:
            bpy.data.objects.remove(obj)
        bpy.data.meshes.remove(me)
        raise


#: The UV map of a head on a template that has a UV layout.
UV_MAP = "UVMap"
#: The UDIM tiles (across, up) that a head's UV map packs side by side.
UV_TILES_PROPERTY = "mimic_uv_tiles"


def corner_uv(obj):
    """(F,3,2) float64: the active UV map's coordinates per corner of each loop triangle (as
    mesh_arrays gives the triangles), or None when the mesh has no UV map."""
    me = obj.data
    if not me.uv_layers or me.uv_layers.active is None:
        return None
    me.calc_loop_triangles()
    loops = np.empty(len(me.loop_triangles) * 3, np.int32)
    me.loop_triangles.foreach_get("loops", loops)
    uv = np.empty(len(me.loops) * 2, np.float32)
    me.uv_layers.active.data.foreach_get("uv", uv)
    return uv.reshape(-1, 2)[loops].reshape(-1, 3, 2).astype(np.float64)


def vertex_colours(obj):
    """(N,3) sRGB in [0, 1] per vertex from the mesh's colour attribute (its active one; a
    corner attribute, as Blender 3.4's PLY importer makes, is averaged over each vertex's
    corners), or None when it has none."""
    me = obj.data
    attrs = me.color_attributes
    if not len(attrs):
        return None
    attr = attrs.active_color if attrs.active_color is not None else attrs[0]
    if attr.domain not in ("POINT", "CORNER"):
        return None
    values = np.empty(len(attr.data) * 4, np.float32)
    attr.data.foreach_get("color_srgb", values)
    values = values.reshape(-1, 4)[:, :3].astype(np.float64)
    if attr.domain == "POINT":
        return values
    corners = np.empty(len(me.loops), np.int32)
    me.loops.foreach_get("vertex_index", corners)
    total = np.zeros((len(me.vertices), 3))
    np.add.at(total, corners, values)
    count = np.bincount(corners, minlength=len(me.vertices))[:, None]
    return total / np.maximum(count, 1)


def remove_object(obj) -> None:
    """Deletes a mesh object made by the add-on and its mesh, leaving nothing behind."""
    me = obj.data
    bpy.data.objects.remove(obj)
    bpy.data.meshes.remove(me)


def select_only(context, active, *others) -> None:
    """Deselects everything else, selects `active` and `others`, and makes `active` active."""
    for o in context.view_layer.objects:
        o.select_set(False)
    for o in (active, *others):
        o.select_set(True)
    context.view_layer.objects.active = active


def set_point_colours(mesh, name: str, rgba: np.ndarray) -> None:
    """A per-vertex colour attribute (float RGBA), made the mesh's active and rendered colour."""
    if name in mesh.color_attributes:
        mesh.color_attributes.remove(mesh.color_attributes[name])
    attr = mesh.color_attributes.new(name, "FLOAT_COLOR", "POINT")
    attr.data.foreach_set("color", np.ascontiguousarray(rgba, np.float32).ravel())
    mesh.color_attributes.active_color = attr
    if hasattr(mesh.color_attributes, "render_color_index"):
        mesh.color_attributes.render_color_index = mesh.color_attributes.active_color_index


def set_point_floats(mesh, name: str, values: np.ndarray) -> None:
    """A per-vertex float attribute."""
    if name in mesh.attributes:
        mesh.attributes.remove(mesh.attributes[name])
    attr = mesh.attributes.new(name, "FLOAT", "POINT")
    attr.data.foreach_set("value", np.ascontiguousarray(values, np.float32))
