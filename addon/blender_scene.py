"""What the render scripts share inside Blender: a Workbench scene, a triangle mesh object with
a vertex colour, and an orthographic camera facing the image plane."""

import math

import bpy
import numpy as np


def mesh_object(name, v, f, rgba=None):
    """A mesh object of vertices `v` (#V by 3, Blender's axes) and triangles `f`, linked to the
    scene, with a point colour attribute "c" (filled from `rgba`, #V by 4, when given) active."""
    me = bpy.data.meshes.new(name)
    me.vertices.add(len(v))
    me.vertices.foreach_set("co", np.asarray(v, np.float32).ravel())
    me.loops.add(f.size)
    me.loops.foreach_set("vertex_index", f.ravel().astype(np.int32))
    me.polygons.add(len(f))
    me.polygons.foreach_set("loop_start", np.arange(0, f.size, 3, dtype=np.int32))
    me.polygons.foreach_set("loop_total", np.full(len(f), 3, np.int32))
    me.update(calc_edges=True)
    attr = me.color_attributes.new("c", "FLOAT_COLOR", "POINT")
    if rgba is not None:
        attr.data.foreach_set("color", np.asarray(rgba, np.float32).ravel())
    me.color_attributes.active_color = attr
    ob = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(ob)
    return ob


def workbench_scene(background):
    """An empty scene that renders vertex colours as given (Workbench, studio light, no
    specular, the Standard view transform rather than Filmic) on a plain `background` colour."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "BLENDER_WORKBENCH"
    shading = scene.display.shading
    shading.light = "STUDIO"
    shading.color_type = "VERTEX"
    shading.show_specular_highlight = False
    scene.view_settings.view_transform = "Standard"
    scene.world = bpy.data.worlds.new("background")
    scene.world.color = background
    return scene


def front_camera(scene, ortho_scale, depth):
    """An orthographic camera looking along +Y at the image plane (x, z), far enough in front of
    a subject `depth` deep that nothing is clipped; made the scene's camera."""
    data = bpy.data.cameras.new("cam")
    data.type = "ORTHO"
    data.ortho_scale = ortho_scale
    data.clip_start = 0.01 * depth
    data.clip_end = 100.0 * depth
    cam = bpy.data.objects.new("cam", data)
    cam.location = (0, -20 * depth, 0)
    cam.rotation_euler = (math.radians(90), 0, 0)
    scene.collection.objects.link(cam)
    scene.camera = cam
    return cam
