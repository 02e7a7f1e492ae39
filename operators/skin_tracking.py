"""The skin followed by its colour, from a person's neutral scan to an expression scan.

Geometry cannot say how far skin slid along the surface in a smile: a cheek stretched is the
same surface wherever each piece of it went. A scan's colour can. Skin carries a pattern
(blotches, freckles, pores) that moves with it, so a patch of the neutral's colour around a
fitted vertex is found again on the expression scan, near where the fit put that vertex, and
where it is found is where that piece of skin went.

For each candidate vertex: a square patch of colour samples is laid in the tangent plane of the
fitted neutral at that vertex (oriented by an edge of the mesh, so that it turns with the skin)
and read off the neutral scan; the same plane at the expression's fitted vertex is read over a
larger square, and the offset whose patch agrees best (normalised cross-correlation over the
three channels) is the vertex's motion along the surface, refined to a fraction of a sample:
the peak is searched again at a finer step, within half a sample of where a parabola through
it puts it, and a parabola through the finer peak places it. A match is kept only where the
patch has a pattern to follow, the agreement is high, and no other offset agrees nearly as
well (a repeated pattern or an edge along which the patch could slide), and only where it
slides as the matches around it do (a patch matched to the wrong spot slides on its own). The
kept matches become soft constraints of a non-rigid ICP (see fit.stage_track).

Skin stretches and turns in a smile, so the expression's search grid is the neutral's patch as
the fit has deformed it around the vertex (local_stretch); and the skin is followed in rounds,
each from the fit the round before left, whose deformation is closer to the skin's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import validate
from ._native import core
from .errors import InputError


@dataclass(frozen=True)
class TrackingSettings:
    #: samples along each side of a patch (odd). A small patch lies on a curved lip without its
    #: corners leaving the scan, and a smile bends the skin under it less than under a large
    #: one; five samples still carry pattern enough to be found (docs/fidelity.md)
    patch: int = 5
    #: between samples (template mm)
    spacing_mm: float = 1.25
    #: how far along the surface a vertex may have slid from where the fit put it (template mm)
    search_mm: float = 7.5
    #: the least agreement (normalised cross-correlation) of a kept match
    min_agreement: float = 0.9
    #: how much better the best offset must agree than any other not next to it
    min_margin: float = 0.02
    #: the least spread of a patch's colour (standard deviation, 0-255 steps) to follow
    min_contrast: float = 1.5
    #: how far a sample may lie from the scan (template mm); beyond it the patch has a hole
    max_gap_mm: float = 2.0
    #: vertices per batch (memory: about 0.2 MB a vertex)
    batch: int = 256
    #: whether the expression's search grid is stretched and turned as the fit has stretched
    #: and turned the skin around each vertex (so that a stretched cheek's pattern still
    #: matches its neutral patch)
    follow_stretch: bool = True
    #: how many times the skin is followed, each round from the fit the round before left
    rounds: int = 2
    #: a track is dropped where its slide differs by more than this from the mean slide of the
    #: tracks around it (template mm; 0: kept regardless), `coherence_rings` edges around
    coherence_mm: float = 2.0
    coherence_rings: int = 3
    #: the peak searched again within half a sample of where it was found, at offsets this many
    #: times finer than the spacing (0 or 1: a parabola through the coarse peak places it). A
    #: correlation over colour read linearly between samples is no parabola near its peak, and
    #: the parabola's error was most of a track's (docs/fidelity.md)
    refine_steps: int = 4

    def validated(self) -> TrackingSettings:
        """These settings, or a clear error naming the first that cannot run."""
        if self.patch < 3 or self.patch % 2 == 0:
            raise InputError(
                f"the tracking patch should be an odd number of samples >= 3, got {self.patch}"
            )
        for name in ("spacing_mm", "search_mm", "max_gap_mm"):
            validate.scalar(f"tracking {name}", getattr(self, name), positive=True)
        validate.scalar("tracking coherence_mm", self.coherence_mm, nonnegative=True)
        validate.integer("tracking coherence_rings", self.coherence_rings, low=1)
        validate.integer("tracking rounds", self.rounds, low=1)
        validate.integer("tracking refine_steps", self.refine_steps, low=0, high=16)
        return self

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class SkinTracks:
    vertices: np.ndarray  #: (M,) template vertex ids followed
    targets: np.ndarray  #: (M,3) where each went, on the expression scan (template space)
    agreement: np.ndarray  #: (M,) the match's normalised cross-correlation
    slide_mm: np.ndarray  #: (M,) how far it lies from where the fit had put the vertex
    candidates: int  #: vertices looked for

    def constraints(self, weight: float):
        """(corners, weights, positions) of the tracks as soft constraints of the core's ICP,
        each of `weight` relative to the ICP's landmark weight."""
        w = np.sqrt(validate.scalar("weight", weight, positive=True))
        n = len(self.vertices)
        corners = np.repeat(self.vertices[:, None], 3, axis=1).astype(np.int32)
        bary = np.zeros((n, 3))
        bary[:, 0] = w
        return corners, bary, self.targets * w

    def as_dict(self) -> dict:
        n = len(self.vertices)
        return {
            "candidates": self.candidates,
            "followed": n,
            "agreement_median": float(np.median(self.agreement)) if n else None,
            "slide_median_mm": float(np.median(self.slide_mm)) if n else None,
            "slide_p95_mm": float(np.percentile(self.slide_mm, 95)) if n else None,
        }


class ColouredSurface:
    """A scan in template space with per-vertex colours, read at any point near it."""

    def __init__(self, surface, colours: np.ndarray):
        c = np.asarray(colours)
        if c.shape != (len(surface.vertices), 3):
            raise InputError(
                f"colours should be one RGB per scan vertex, ({len(surface.vertices)}, 3); "
                f"got {c.shape}"
            )
        self.surface = surface
        self.colours = c.astype(np.float32)

    def read(self, points: np.ndarray, max_distance: float):
        """(colours (M,3), found (M,)) at the scan's closest point to each of `points`."""
        hits = self.surface.bvh.closest_points(points, max_distance)
        tri = np.asarray(hits.triangle)
        found = tri >= 0
        corners = self.surface.faces[np.where(found, tri, 0)]
        bary = np.asarray(hits.barycentric, np.float32)
        col = (self.colours[corners] * bary[:, :, None]).sum(axis=1)
        return np.where(found[:, None], col, 0.0), found


def tangent_frames(vertices: np.ndarray, faces: np.ndarray):
    """(normals, u, v) per vertex: u the direction of one fixed edge of the vertex (its next
    corner in the first triangle that holds it) in the tangent plane, v = n x u. The same edge
    on two fitted heads of one template gives frames that turn with the skin."""
    n = np.asarray(core.vertex_normals(vertices, faces))
    flat = faces.ravel()
    _, first = np.unique(flat, return_index=True)
    owner = np.zeros(len(vertices), np.int64)
    owner[flat[first]] = first
    nxt = faces[owner // 3, (owner % 3 + 1) % 3]
    e = vertices[nxt] - vertices
    u = e - (e * n).sum(1, keepdims=True) * n
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-12)
    return n, u, np.cross(n, u)


def local_stretch(neutral_vertices, nu, nv, expression_vertices, eu, ev, faces):
    """(V, 2, 2) per vertex: the linear map that best carries its one ring from the neutral's
    tangent plane (axes nu, nv) into the expression's (axes eu, ev), by least squares over the
    edges to its neighbours. Its singular values are held to [1/2, 2], so that a folded or
    degenerate ring cannot collapse a search grid."""
    f = np.asarray(faces)
    a = f.ravel()
    b = np.roll(f, -1, axis=1).ravel()
    c = np.roll(f, 1, axis=1).ravel()
    centre = np.concatenate([a, a])
    other = np.concatenate([b, c])
    dn = neutral_vertices[other] - neutral_vertices[centre]
    de = expression_vertices[other] - expression_vertices[centre]
    x = np.stack([(dn * nu[centre]).sum(1), (dn * nv[centre]).sum(1)], axis=1)
    y = np.stack([(de * eu[centre]).sum(1), (de * ev[centre]).sum(1)], axis=1)
    n = len(neutral_vertices)
    xx = np.zeros((n, 2, 2))
    yx = np.zeros((n, 2, 2))
    np.add.at(xx, centre, x[:, :, None] * x[:, None, :])
    np.add.at(yx, centre, y[:, :, None] * x[:, None, :])
    eye = np.eye(2)
    # A ring too small to say (a vertex without neighbours) maps by the identity.
    ok = (np.linalg.det(xx) > 1e-12)[:, None, None]
    m = np.where(ok, yx, eye) @ np.linalg.inv(np.where(ok, xx, eye))
    uu, sv, vt = np.linalg.svd(m)
    held = uu * np.clip(sv, 0.5, 2.0)[:, None, :] @ vt
    # A reflection (a folded ring) is no stretch to follow.
    return np.where((np.linalg.det(m) > 0)[:, None, None], held, eye)


def _grid(centres, u, v, half: int, spacing: float) -> np.ndarray:
    """(M, 2h+1, 2h+1, 3) points of a square grid in each tangent plane."""
    k = np.arange(-half, half + 1) * spacing
    return (
        centres[:, None, None, :]
        + k[None, :, None, None] * u[:, None, None, :]
        + k[None, None, :, None] * v[:, None, None, :]
    )


def _normalised(x: np.ndarray, spatial, channel: int) -> tuple[np.ndarray, np.ndarray]:
    """Patches x less each channel's mean over the `spatial` axes, over unit norm (over those
    and the `channel` axis), and their standard deviation: a skin tone's brightness and hue do
    not count, only its pattern."""
    x = x - x.mean(axis=spatial, keepdims=True)
    every = tuple(spatial) + (channel,)
    norm = np.sqrt((x**2).sum(axis=every, keepdims=True))
    count = np.prod([x.shape[a] for a in every])
    return x / np.maximum(norm, 1e-9), (norm / np.sqrt(count)).squeeze(every)


def _correlation(area: np.ndarray, patches: np.ndarray) -> np.ndarray:
    """(M, o, o): the normalised cross-correlation of each of `patches` (M, p, p, 3, as
    _normalised gives them: each channel's mean removed, unit norm) with every p x p window of
    its `area` (M, g, g, 3), each window's channel means removed. Since a patch's samples sum to
    zero in each channel, a window's mean adds nothing to the products, and only its spread is
    needed, which box sums give (summed-area tables) without a copy of every window."""
    p = patches.shape[1]
    # Centred on each area's own mean, so that the sums keep their precision.
    a = area - area.mean(axis=(1, 2), keepdims=True)
    win = np.lib.stride_tricks.sliding_window_view(a, (p, p), axis=(1, 2))  # (M, o, o, 3, p, p)
    products = np.einsum("moacpq,mpqc->moa", win, patches, optimize=True)

    def box(x):
        c = np.zeros((x.shape[0], x.shape[1] + 1, x.shape[2] + 1, x.shape[3]))
        c[:, 1:, 1:] = np.cumsum(np.cumsum(x, axis=1), axis=2)
        return c[:, p:, p:] - c[:, :-p, p:] - c[:, p:, :-p] + c[:, :-p, :-p]

    a64 = a.astype(np.float64)
    spread2 = (box(a64 * a64) - box(a64) ** 2 / (p * p)).sum(axis=-1)
    # A window of one flat colour agrees with nothing; elsewhere rounding may not carry a score
    # past what a correlation can be.
    flat = spread2 <= 1e-6
    scores = products / np.sqrt(np.where(flat, 1.0, spread2)).astype(np.float32)
    return np.where(flat, 0.0, np.clip(scores, -1.0, 1.0))


def _peak_offset(scores: np.ndarray, i: np.ndarray, j: np.ndarray) -> tuple:
    """Sub-sample offsets of peaks (i, j) by a parabola through each axis's neighbours."""
    s = scores.shape[1]
    rows = np.arange(len(i))

    def refine(centre, before, after, inside):
        d = before - 2 * centre + after
        off = np.where(inside & (d < -1e-9), 0.5 * (before - after) / np.where(d == 0, 1, d), 0)
        return np.clip(off, -0.5, 0.5)

    c = scores[rows, i, j]
    ii, jj = np.clip(i, 1, s - 2), np.clip(j, 1, s - 2)
    di = refine(c, scores[rows, ii - 1, j], scores[rows, ii + 1, j], (i > 0) & (i < s - 1))
    dj = refine(c, scores[rows, i, jj - 1], scores[rows, i, jj + 1], (j > 0) & (j < s - 1))
    return i + di, j + dj


def _refine(expression, centres, u, v, patches, a, c, s):
    """(a, c): each peak found again among offsets a `s.refine_steps`-th of a sample apart,
    within half a sample of (a, c) (the parabola's estimate is that close), and refined by a
    parabola there."""
    m, p = patches.shape[:2]
    steps = s.refine_steps
    q = s.spacing_mm / steps
    r = (steps + 1) // 2  # fine offsets each side
    o = 2 * r + 1
    n = steps * (p - 1) + o  # fine samples along a side: every window's, at every offset
    pts = _grid(centres + a[:, None] * u + c[:, None] * v, u, v, n // 2, q).reshape(-1, 3)
    col, found = expression.read(pts, s.max_gap_mm)
    area = col.reshape(m, n, n, 3)
    hole = ~found.reshape(m, n, n)
    # The window at fine offset (i, j) takes every `steps`-th fine sample from there.
    idx = np.arange(o)[:, None] + steps * np.arange(p)[None, :]
    ii, jj = idx[:, None, :, None], idx[None, :, None, :]
    # Each window scored as the coarse search scores its windows: one patch-sized area each.
    w = area[:, ii, jj].reshape(m * o * o, p, p, 3)
    scores = _correlation(w, np.repeat(patches, o * o, axis=0)).reshape(m, o, o)
    scores = np.where(hole[:, ii, jj].any(axis=(3, 4)), -1.0, scores)
    bi, bj = np.divmod(scores.reshape(m, -1).argmax(axis=1), o)
    fi, fj = _peak_offset(scores, bi, bj)
    return a + (fi - r) * q, c + (fj - r) * q


def track_skin(
    neutral: ColouredSurface,
    neutral_vertices: np.ndarray,
    expression: ColouredSurface,
    expression_vertices: np.ndarray,
    faces: np.ndarray,
    candidates: np.ndarray,
    settings: TrackingSettings | None = None,
) -> SkinTracks:
    """Where each candidate vertex of the fitted expression really went, by the colour around
    it on the neutral (see the module's docstring). Both heads are one template's vertices in
    template space, each on its own scan."""
    s = (TrackingSettings() if settings is None else settings).validated()
    nv = validate.points("neutral vertices", neutral_vertices)
    ev = validate.points("expression vertices", expression_vertices, rows=len(nv))
    ids = np.flatnonzero(validate.mask("candidates", candidates, len(nv)))
    half = s.patch // 2
    reach = int(round(s.search_mm / s.spacing_mm))
    _, nu, nvv = tangent_frames(nv, faces)
    _, eu, evv = tangent_frames(ev, faces)
    if s.follow_stretch:
        # The expression's grid axes are the images of the neutral's: its windows are the
        # neutral's patch as the fit has deformed it.
        m = local_stretch(nv, nu, nvv, ev, eu, evv, faces)
        eu, evv = (
            m[:, 0, 0, None] * eu + m[:, 1, 0, None] * evv,
            m[:, 0, 1, None] * eu + m[:, 1, 1, None] * evv,
        )
    kept_v, kept_t, kept_a, kept_d = [], [], [], []
    for start in range(0, len(ids), s.batch):
        b = ids[start : start + s.batch]
        m = len(b)
        # The neutral's patch around each vertex.
        pts = _grid(nv[b], nu[b], nvv[b], half, s.spacing_mm).reshape(-1, 3)
        col, found = neutral.read(pts, s.max_gap_mm)
        patch = col.reshape(m, s.patch, s.patch, 3)
        whole = found.reshape(m, -1).all(axis=1)
        tmpl, contrast = _normalised(patch, (1, 2), 3)
        # The expression's colour over the search square.
        g = 2 * (reach + half) + 1
        pts = _grid(ev[b], eu[b], evv[b], reach + half, s.spacing_mm).reshape(-1, 3)
        col, found = expression.read(pts, s.max_gap_mm)
        area = col.reshape(m, g, g, 3)
        hole = ~found.reshape(m, g, g)
        # Every offset's agreement (m, o, o) with the neutral's patch.
        scores = _correlation(area, tmpl)
        holes = np.lib.stride_tricks.sliding_window_view(hole, (s.patch, s.patch), axis=(1, 2))
        scores = np.where(holes.any(axis=(3, 4)), -1.0, scores)
        o = scores.shape[1]
        flat = scores.reshape(m, -1)
        best = flat.argmax(axis=1)
        bi, bj = np.divmod(best, o)
        top = flat[np.arange(m), best]
        # The best offset not next to the peak: a pattern that repeats, or an edge to slide on.
        ii, jj = np.meshgrid(np.arange(o), np.arange(o), indexing="ij")
        near = (np.abs(ii[None] - bi[:, None, None]) <= 1) & (
            np.abs(jj[None] - bj[:, None, None]) <= 1
        )
        second = np.where(near, -1.0, scores).reshape(m, -1).max(axis=1)
        ok = (
            whole
            & (contrast >= s.min_contrast)
            & (top >= s.min_agreement)
            & (top - second >= s.min_margin)
        )
        if not ok.any():
            continue
        fi, fj = _peak_offset(scores, bi, bj)
        a = (fi - reach) * s.spacing_mm
        c = (fj - reach) * s.spacing_mm
        if s.refine_steps > 1:
            k = np.flatnonzero(ok)
            a[k], c[k] = _refine(expression, ev[b[k]], eu[b[k]], evv[b[k]], tmpl[k], a[k], c[k], s)
        goal = ev[b] + a[:, None] * eu[b] + c[:, None] * evv[b]
        slide = np.linalg.norm(goal - ev[b], axis=1)
        hits = expression.surface.bvh.closest_points(goal[ok], s.max_gap_mm)
        on = np.asarray(hits.triangle) >= 0
        sel = np.flatnonzero(ok)[on]
        kept_v.append(b[sel])
        kept_t.append(np.asarray(hits.points)[on])
        kept_a.append(top[sel])
        kept_d.append(slide[sel])
    cat = lambda xs, shape: np.concatenate(xs) if xs else np.zeros(shape)  # noqa: E731
    tracks = SkinTracks(
        cat(kept_v, (0,)).astype(np.int64),
        cat(kept_t, (0, 3)),
        cat(kept_a, (0,)),
        cat(kept_d, (0,)),
        len(ids),
    )
    if s.coherence_mm > 0 and len(tracks.vertices):
        keep = coherent(tracks, ev, faces, s.coherence_mm, s.coherence_rings)
        tracks = SkinTracks(
            tracks.vertices[keep],
            tracks.targets[keep],
            tracks.agreement[keep],
            tracks.slide_mm[keep],
            tracks.candidates,
        )
    return tracks


def coherent(tracks: SkinTracks, vertices, faces, limit_mm: float, rings: int) -> np.ndarray:
    """(M,) which tracks slide as the tracks around them do: a patch matched to the wrong spot
    (a pattern repeated, or a search started far off) slides on its own, while skin pulls its
    neighbours along. The slides are spread `rings` times over the mesh's edges, each time
    adding every vertex's neighbours to it, which weighs the tracks near a vertex more than
    those far off; a track whose slide differs from that local mean by more than `limit_mm` is
    dropped. The mean is taken twice, the second time without the tracks the first dropped,
    so that wrong ones do not carry a right one away. (A track's own slide has a small share
    of its mean, among the many walks to its neighbours.)"""
    n = len(vertices)
    f = np.asarray(faces)
    edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    edges = np.unique(np.sort(edges, axis=1), axis=0)
    slide = tracks.targets - vertices[tracks.vertices]
    keep = np.ones(len(slide), bool)
    for _ in range(2):
        total = np.zeros((n, 4))
        total[tracks.vertices[keep], :3] = slide[keep]
        total[tracks.vertices[keep], 3] = 1.0
        for _ in range(rings):
            spread = total.copy()
            np.add.at(spread, edges[:, 0], total[edges[:, 1]])
            np.add.at(spread, edges[:, 1], total[edges[:, 0]])
            total = spread
        around = total[tracks.vertices]
        mean = around[:, :3] / np.maximum(around[:, 3:], 1e-12)
        keep = (around[:, 3] > 0) & (np.linalg.norm(slide - mean, axis=1) <= limit_mm)
    return keep
