"""The scan's colour baked onto a fitted head's UV layout: one texture per head, as an artist's
texturing tools make it.

Every texel that a head triangle covers in UV space is a point on the head's surface. Its colour
is the scan's at the point of the scan nearest to it: the scan's vertex colours, interpolated
over the nearest triangle, or its own texture at that point's texture coordinates. Texels whose
point is farther from the scan than `max_distance_mm` (the back of the head where a scanner saw
nothing, holes) are not taken from the scan; they are filled with the skin's median colour, and
the texels around every island are padded with their neighbours' colours so that filtering does
not bleed the fill across the UV seams.

A layout over several UV tiles (UDIM: the ICT head's face is in [0, 1) x [0, 1) and the back of
its head and neck in [1, 2) x [0, 1)) is packed into the unit square first (`pack_tiles`: the
coordinates divided by the number of tiles across and up), which is how the add-on gives heads
their UV map, so that every tool reads it without a mapping; the image then holds the tiles side
by side, each `size` texels on a side.

All colours stay as the files hold them (sRGB-encoded values in [0, 1]).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import validate
from ._native import core
from .errors import InputError

#: The sizes a baked texture may have, in texels on a side.
SIZES = (256, 512, 1024, 2048, 4096)


@dataclass
class BakedTexture:
    """`pixels` (H, W, 4) float32 RGBA, row 0 at the bottom (v = 0), as Blender's images and
    OBJ's texture coordinates have it; `covered` (H, W) bool: the texels that came from the
    scan. `tiles` (across, up): the UV tiles the image holds, side by side."""

    pixels: np.ndarray
    tiles: tuple
    covered: np.ndarray
    #: texels that any head triangle covers
    inside: np.ndarray
    #: median distance from the covered texels' points to the scan, mm
    median_distance_mm: float

    @property
    def coverage(self) -> float:
        """The share of the head's texels (those inside its UV islands) taken from the scan."""
        n = int(self.inside.sum())
        return float(self.covered.sum()) / n if n else 0.0


def uv_tiles(corner_uv: np.ndarray) -> tuple:
    """(across, up): how many unit UV tiles the layout spans from (0, 0)."""
    if corner_uv.min() < 0:
        raise InputError(
            "the head's UV layout has negative coordinates; Mimic bakes layouts in "
            "the positive quadrant (UDIM tiles 1001 and up)"
        )
    hi = np.ceil(corner_uv.reshape(-1, 2).max(axis=0) - 1e-9).astype(int)
    return int(max(hi[0], 1)), int(max(hi[1], 1))


def pack_tiles(corner_uv: np.ndarray) -> tuple:
    """(the layout packed into the unit square, its tiles (across, up)): a UDIM layout's tiles
    side by side, as one image holds them."""
    tiles = uv_tiles(corner_uv)
    return corner_uv / np.array(tiles, np.float64), tiles


def rasterize(corner_uv: np.ndarray, width: int, height: int | None = None, chunk=4_000_000):
    """(texel ids, triangle, barycentric (T,3)): every texel of a width x height image over the
    unit square whose centre lies in a triangle of the UV layout `corner_uv` (F,3,2), once (the
    first triangle that holds it). Texel ids are row * width + column."""
    height = width if height is None else height
    size = np.array([width, height])
    p = corner_uv * size  # texel space: texel (x, y) spans [x, x + 1) x [y, y + 1)
    lo = np.floor(p.min(axis=1) - 0.5).astype(np.int64)
    hi = np.ceil(p.max(axis=1) - 0.5).astype(np.int64)
    lo, hi = np.clip(lo, 0, size - 1), np.clip(hi, 0, size - 1)
    w, h = hi[:, 0] - lo[:, 0] + 1, hi[:, 1] - lo[:, 1] + 1
    counts = np.where((w > 0) & (h > 0), w * h, 0)
    # The inverse of each triangle's edge matrix, for barycentric coordinates.
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    usable = np.abs(det) > 1e-12
    counts = np.where(usable, counts, 0)
    safe = np.where(usable, det, 1.0)
    ids, tris, bary = [], [], []
    order = np.arange(len(p))
    start = 0
    cum = np.cumsum(counts)
    while start < len(p):
        # Triangles whose candidate texels fit in one chunk of memory.
        base = cum[start - 1] if start else 0
        stop = max(int(np.searchsorted(cum, base + chunk, side="right")), start + 1)
        sel = order[start:stop]
        n = counts[sel]
        t = np.repeat(sel, n)
        k = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
        x = lo[t, 0] + k % w[t]
        y = lo[t, 1] + k // w[t]
        d = np.stack([x + 0.5, y + 0.5], axis=1) - p[t, 0]
        b1 = (d[:, 0] * e2[t, 1] - d[:, 1] * e2[t, 0]) / safe[t]
        b2 = (e1[t, 0] * d[:, 1] - e1[t, 1] * d[:, 0]) / safe[t]
        b0 = 1.0 - b1 - b2
        eps = -1e-9
        inside = (b0 >= eps) & (b1 >= eps) & (b2 >= eps)
        ids.append(y[inside] * width + x[inside])
        tris.append(t[inside])
        bary.append(np.stack([b0, b1, b2], axis=1)[inside])
        start = stop
    ids, tris, bary = np.concatenate(ids), np.concatenate(tris), np.concatenate(bary)
    ids, first = np.unique(ids, return_index=True)
    return ids, tris[first], bary[first]


def _sample_texture(texture: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear samples (N,C) of `texture` (H,W,C), row 0 at v = 0, repeating outside [0, 1)."""
    h, w = texture.shape[:2]
    x = (uv[:, 0] % 1.0) * w - 0.5
    y = (uv[:, 1] % 1.0) * h - 0.5
    x0, y0 = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    x0, x1 = x0 % w, (x0 + 1) % w
    y0, y1 = y0 % h, (y0 + 1) % h
    top = texture[y0, x0] * (1 - fx) + texture[y0, x1] * fx
    bottom = texture[y1, x0] * (1 - fx) + texture[y1, x1] * fx
    return top * (1 - fy) + bottom * fy


def _pad(pixels: np.ndarray, filled: np.ndarray, texels: int) -> np.ndarray:
    """`filled` grown by `texels` rings, each new texel the mean of its filled 4-neighbours."""
    pixels, filled = pixels.copy(), filled.copy()
    for _ in range(texels):
        total = np.zeros_like(pixels)
        count = np.zeros(filled.shape, np.float32)
        for axis, shift in ((0, 1), (0, -1), (1, 1), (1, -1)):
            total += np.roll(pixels * filled[..., None], shift, axis=axis)
            count += np.roll(filled, shift, axis=axis)
        grow = ~filled & (count > 0)
        if not grow.any():
            break
        pixels[grow] = total[grow] / count[grow][:, None]
        filled |= grow
    return pixels


def bake_scan_colour(
    head_vertices,
    head_faces,
    corner_uv,
    scan_vertices,
    scan_faces,
    *,
    vertex_colours=None,
    texture=None,
    scan_corner_uv=None,
    size: int = 1024,
    tiles: tuple = (1, 1),
    max_distance_mm: float = 3.0,
    padding: int = 4,
    progress=None,
) -> BakedTexture:
    """Bakes a scan's colour onto the head's UV layout `corner_uv` (F,3,2) in the unit square,
    an image `tiles` (across, up) UV tiles of `size` texels (see pack_tiles and the module's
    docstring).

    The head and the scan are in one frame and in millimetres. The scan's colour is either
    `vertex_colours` (N,3) or (N,4) in [0, 1], one per scan vertex, or `texture` (H,W,3|4) in
    [0, 1] with `scan_corner_uv` (F,3,2), its texture coordinates per corner of `scan_faces`.
    """
    head_vertices = validate.points("head vertices", head_vertices, min_rows=3)
    head_faces = validate.triangles("head faces", head_faces, len(head_vertices))
    if corner_uv is None:
        raise InputError("the head has no UV layout to bake onto")
    corner_uv = validate.corner_uv("the head's texture coordinates", corner_uv, len(head_faces))
    scan_vertices = validate.points("scan vertices", scan_vertices, min_rows=3)
    scan_faces = validate.triangles("scan faces", scan_faces, len(scan_vertices))
    if int(size) not in SIZES:
        raise InputError(f"a baked texture is {', '.join(map(str, SIZES))} texels wide, not {size}")
    size = int(size)
    max_distance_mm = validate.scalar("max_distance_mm", max_distance_mm, positive=True)
    if (vertex_colours is None) == (texture is None):
        raise InputError("give the scan's colour as vertex colours or as a texture, one of them")
    if vertex_colours is not None:
        colours = np.asarray(vertex_colours, np.float64)
        if colours.ndim != 2 or colours.shape[0] != len(scan_vertices) or colours.shape[1] < 3:
            raise InputError(
                f"the scan's vertex colours should be ({len(scan_vertices)}, 3), one RGB per "
                f"vertex; got {colours.shape}"
            )
        colours = colours[:, :3]
        if not np.all(np.isfinite(colours)):
            raise InputError("the scan's vertex colours hold NaN or infinite values")
    else:
        texture = np.asarray(texture, np.float64)
        if texture.ndim != 3 or texture.shape[2] < 3 or min(texture.shape[:2]) < 1:
            raise InputError(f"the scan's texture should be (H,W,3), got {texture.shape}")
        texture = texture[..., :3]
        if scan_corner_uv is None:
            raise InputError("the scan has a texture but no texture coordinates (UV map)")
        scan_corner_uv = validate.corner_uv(
            "the scan's texture coordinates", scan_corner_uv, len(scan_faces)
        )

    def step(stage, fraction):
        if progress is not None:
            progress(stage, fraction)

    step("laying out the texels", 0.0)
    tiles = tuple(int(t) for t in tiles)
    if len(tiles) != 2 or min(tiles) < 1 or max(tiles) > 10:
        raise InputError(f"tiles should be (across, up), each 1 to 10; got {tiles}")
    width, height = size * tiles[0], size * tiles[1]
    ids, tri, bary = rasterize(corner_uv, width, height)
    points = np.einsum("tk,tkd->td", bary, head_vertices[head_faces[tri]])
    step("finding the scan", 0.3)
    hits = core.TriangleBvh(scan_vertices, scan_faces).closest_points(points)
    distance = np.asarray(hits.distance)
    near = distance <= max_distance_mm
    step("sampling the colour", 0.8)
    st = np.asarray(hits.triangle)[near]
    sb = np.asarray(hits.barycentric)[near]
    if vertex_colours is not None:
        rgb = np.einsum("tk,tkc->tc", sb, colours[scan_faces[st]])
    else:
        uv = np.einsum("tk,tkd->td", sb, scan_corner_uv[st])
        rgb = _sample_texture(texture, uv)
    pixels = np.zeros((width * height, 4), np.float32)
    inside = np.zeros(width * height, bool)
    covered = np.zeros(width * height, bool)
    inside[ids] = True
    covered[ids[near]] = True
    if covered.any():
        fill = np.median(rgb, axis=0)
    else:
        fill = np.full(3, 0.5)
    pixels[ids, :3] = fill
    pixels[ids[near], :3] = rgb
    pixels[:, 3] = 1.0
    pixels = pixels.reshape(height, width, 4)
    pixels = _pad(pixels, inside.reshape(height, width), padding)
    step("done", 1.0)
    return BakedTexture(
        pixels=np.clip(pixels, 0.0, 1.0).astype(np.float32),
        tiles=tiles,
        covered=covered.reshape(height, width),
        inside=inside.reshape(height, width),
        median_distance_mm=float(np.median(distance[near])) if near.any() else float("nan"),
    )
