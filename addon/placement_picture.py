"""The picture shown in the 3D view while landmarks are placed: the generic head's face from the
front in the view's bottom-left corner, the set's landmarks on it (grey to place, green placed)
and the next one large in red, with its name below."""

import blf
import bpy
import gpu
from gpu_extras.batch import batch_for_shader

#: The picture's size and its margin from the view's corner, in pixels at ui_scale 1.
WIDTH, HEIGHT, MARGIN = 190, 230, 20


def _shader(points=False):
    if bpy.app.version < (4, 0, 0):
        return gpu.shader.from_builtin("2D_UNIFORM_COLOR")
    return gpu.shader.from_builtin("POINT_UNIFORM_COLOR" if points else "UNIFORM_COLOR")


def _draw(shader, kind, points, colour):
    if len(points) == 0:
        return
    batch = batch_for_shader(shader, kind, {"pos": [tuple(p) for p in points]})
    shader.bind()
    shader.uniform_float("color", colour)
    batch.draw(shader)


def draw(session) -> None:
    """Draws `session`'s picture (a POST_PIXEL handler of the 3D view)."""
    scale = bpy.context.preferences.view.ui_scale
    w, h, m = WIDTH * scale, HEIGHT * scale, MARGIN * scale
    pic = session.picture(w, h)
    if not pic:
        return
    shader, dots = _shader(), _shader(points=True)
    gpu.state.blend_set("ALPHA")
    x0, y0 = m, m + 24 * scale
    box = [
        (x0 - 6, y0 - 30 * scale),
        (x0 + w + 6, y0 - 30 * scale),
        (x0 + w + 6, y0 + h + 6),
        (x0 - 6, y0 + h + 6),
    ]
    _draw(shader, "TRIS", [box[0], box[1], box[2], box[0], box[2], box[3]], (0.05, 0.05, 0.05, 0.7))
    shift = (x0, y0)

    def at(points):
        return [(p[0] + shift[0], p[1] + shift[1]) for p in points]

    gpu.state.point_size_set(max(1.0, 1.5 * scale))
    _draw(dots, "POINTS", at(pic["face"]), (0.75, 0.72, 0.68, 0.35))
    gpu.state.point_size_set(5.0 * scale)
    _draw(dots, "POINTS", at(pic["to place"]), (0.6, 0.6, 0.6, 1.0))
    _draw(dots, "POINTS", at(pic["placed"]), (0.2, 0.85, 0.3, 1.0))
    if pic["current"] is not None:
        gpu.state.point_size_set(14.0 * scale)
        _draw(dots, "POINTS", at([pic["current"]]), (1.0, 0.15, 0.1, 1.0))
    gpu.state.point_size_set(1.0)
    gpu.state.blend_set("NONE")
    font = 0
    size = 12 * scale
    try:
        blf.size(font, size)
    except TypeError:  # Blender 3.4 wants the dpi
        blf.size(font, size, 72)
    blf.color(font, 1.0, 1.0, 1.0, 1.0)
    blf.position(font, x0, y0 - 20 * scale, 0)
    text = session.current or "all placed: Enter"
    if session.mirror:
        text += "  (mirror on)"
    blf.draw(font, text)
