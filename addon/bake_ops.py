"""Bake Scan Colour: the scan's vertex colours or texture baked onto a fitted head's UV map, as
an image in a material of the head's own (operators/bake.py computes it)."""

import bpy
import numpy as np

from . import blender_mesh, shape_keys
from .operators.bake import SIZES, bake_scan_colour
from .operators.errors import InputError, expected_errors
from .progress import WindowProgress

_ERRORS = expected_errors()
#: Below this share of the head's texels taken from the scan, the bake is refused: the scan is
#: not where the head is, or the two are of different people.
MIN_COVERAGE = 0.05


def _is_head(obj) -> bool:
    return obj is not None and obj.type == "MESH" and bool(obj.get(shape_keys.TEMPLATE_PROPERTY))


def _scan_of(context, head):
    """The scan to bake from: the other selected mesh that Mimic did not make, else the scan the
    head was fitted to (its fit record names it)."""
    others = [
        o
        for o in context.selected_objects
        if o is not head and o.type == "MESH" and not _is_head(o)
    ]
    if len(others) > 1:
        raise InputError(
            f"{len(others)} scans are selected ({', '.join(o.name for o in others)}): select "
            "one, the scan this head was fitted to"
        )
    if others:
        return others[0]
    scan = shape_keys.fitted_scan(context, head)
    if scan is None:
        raise InputError(
            f"which scan {head.name} shows is not known: select the scan as well "
            "(the head active)"
        )
    return scan


def _linear_to_srgb(c: np.ndarray) -> np.ndarray:
    c = np.clip(c, 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def _texture(scan):
    """(H,W,3) sRGB in [0, 1] of the image the scan's material shows (the one feeding a Base
    Color, else the first image texture), or None."""
    images = []
    for slot in scan.material_slots:
        mat = slot.material
        if mat is None or not mat.use_nodes or mat.node_tree is None:
            continue
        for node in mat.node_tree.nodes:
            if node.type == "TEX_IMAGE" and node.image is not None:
                feeds_colour = any(
                    link.to_socket.name in ("Base Color", "Color") for link in node.outputs[0].links
                )
                images.append((not feeds_colour, node.image))
    if not images:
        return None
    image = sorted(images, key=lambda x: x[0])[0][1]
    w, h = image.size
    if w == 0 or h == 0:
        raise InputError(f"the image {image.name!r} of the scan's material could not be loaded")
    pixels = np.empty(w * h * image.channels, np.float32)
    image.pixels.foreach_get(pixels)
    rgb = pixels.reshape(h, w, image.channels)[..., :3].astype(np.float64)
    return _linear_to_srgb(rgb) if image.is_float else rgb


def _material(head, image):
    """A material of the head's own that shows `image` through its UV map."""
    mat = bpy.data.materials.new(f"{head.name} skin")
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf = next(n for n in nodes if n.type == "BSDF_PRINCIPLED")
    x, y = bsdf.location.x, bsdf.location.y
    tex = nodes.new("ShaderNodeTexImage")
    tex.image = image
    tex.extension = "EXTEND"
    tex.location = (x - 320, y)
    links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    uv = nodes.new("ShaderNodeUVMap")
    uv.uv_map = blender_mesh.UV_MAP
    uv.location = (x - 520, y)
    links.new(uv.outputs["UV"], tex.inputs["Vector"])
    return mat


class MIMIC_OT_bake_scan_colour(bpy.types.Operator):
    """Bake the scan's colour (its vertex colours or its texture) onto the active fitted head's
    UV map, as an image in a material of the head's own"""

    bl_idname = "mimic.bake_scan_colour"
    bl_label = "Bake Scan Colour"
    bl_options = {"REGISTER", "UNDO"}

    size: bpy.props.EnumProperty(
        name="Size",
        items=[(str(s), f"{s} px", f"Each UV tile {s} texels on a side") for s in SIZES],
        default="1024",
    )
    max_distance: bpy.props.FloatProperty(
        name="Reach",
        description="How far from the head the scan may be, in mm, and still give its colour; "
        "farther texels take the skin's median colour",
        default=3.0,
        min=0.1,
        max=50.0,
        subtype="DISTANCE",
    )

    @classmethod
    def poll(cls, context):
        head = context.active_object
        if not _is_head(head):
            cls.poll_message_set("Select the fitted head (active) and its scan")
            return False
        if not head.data.uv_layers:
            cls.poll_message_set(f"{head.name} has no UV map: its template has no UV layout")
            return False
        return True

    def execute(self, context):
        head = context.active_object
        try:
            scan = _scan_of(context, head)
            colours = blender_mesh.vertex_colours(scan)
            texture = None if colours is not None else _texture(scan)
            if colours is None and texture is None:
                raise InputError(
                    f"{scan.name} has no colour to bake: neither a colour attribute nor an "
                    "image texture in its material"
                )
            scan_v, scan_f = blender_mesh.mesh_arrays(scan)
            scan_uv = None
            if texture is not None:
                scan_uv = blender_mesh.corner_uv(scan)
                if scan_uv is None:
                    raise InputError(f"{scan.name} has a texture but no UV map to read it by")
            head_v, head_f = blender_mesh.mesh_arrays(head)
            head_uv = blender_mesh.corner_uv(head)
            # Both in the scan's frame, in millimetres.
            mm = shape_keys.mm_per_unit(head) or 1.0
            head_v = shape_keys.world_vertices_in(scan, head, shape_keys.neutral_vertices(head))
            size = int(self.size)
            tiles = tuple(int(t) for t in head.get(blender_mesh.UV_TILES_PROPERTY, (1, 1)))
            with WindowProgress(context) as progress:
                baked = bake_scan_colour(
                    head_v * mm,
                    head_f,
                    head_uv,
                    scan_v * mm,
                    scan_f,
                    vertex_colours=colours,
                    texture=texture,
                    scan_corner_uv=scan_uv,
                    size=size,
                    tiles=tiles,
                    max_distance_mm=self.max_distance,
                    progress=progress,
                )
            if baked.coverage < MIN_COVERAGE:
                raise InputError(
                    f"only {100 * baked.coverage:.1f}% of {head.name} lies within "
                    f"{self.max_distance:g} mm of {scan.name}: is it this head's scan? (Bake "
                    "the scan the head was fitted to, or raise Reach)"
                )
        except _ERRORS as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        name = f"{head.name} colour"
        old = bpy.data.images.get(name)
        if old is not None:
            bpy.data.images.remove(old)
        height, width = baked.pixels.shape[:2]
        image = bpy.data.images.new(name, width, height, alpha=False)
        image.pixels.foreach_set(baked.pixels.ravel())
        image.pack()
        mat = _material(head, image)
        if head.data.materials:
            head.data.materials[0] = mat
        else:
            head.data.materials.append(mat)
        for screen in bpy.data.screens:
            for area in screen.areas:
                if area.type == "VIEW_3D":
                    area.spaces.active.shading.color_type = "TEXTURE"
        self.report(
            {"INFO"},
            f"Baked {scan.name}'s colour onto {head.name}: {width} x {height} image {name!r}, "
            f"{100 * baked.coverage:.0f}% of the head's texels from the scan (median "
            f"{baked.median_distance_mm:.2f} mm away), the rest in the skin's median colour",
        )
        return {"FINISHED"}
