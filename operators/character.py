"""Motion carried from a fitted head onto a character mesh of another topology.

An artist's character is fitted like a scan (the template's head laid over its face), expressions
are cloned onto that fit, and each of the character's vertices then follows the point of the fit
nearest to it at rest: the triangle and barycentric coordinates found once (`CharacterBinding`),
and every expression's offsets interpolated there. Vertices within `reach_mm` of the fit follow it
fully; the weight falls smoothly to zero at twice that distance, so parts of the character that
the head does not cover (the body, the inside of the mouth, hair) stay where they are.
"""

from __future__ import annotations

import numpy as np

from . import validate
from ._native import core
from .errors import InputError


def _smoothstep(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


class CharacterBinding:
    """Where each character vertex sits on the fitted head at rest.

    `head_vertices` and `character_vertices` are in one frame and in millimetres.
    """

    def __init__(self, head_vertices, head_faces, character_vertices, reach_mm: float = 2.0):
        head_vertices = validate.points("fitted head vertices", head_vertices, min_rows=3)
        self.head_faces = validate.triangles("fitted head faces", head_faces, len(head_vertices))
        character_vertices = validate.points("character vertices", character_vertices, min_rows=1)
        self.reach_mm = validate.scalar("reach_mm", reach_mm, positive=True)
        self.num_head_vertices = len(head_vertices)
        hits = core.TriangleBvh(head_vertices, self.head_faces).closest_points(
            character_vertices, 2.0 * self.reach_mm
        )
        self.triangle = np.asarray(hits.triangle)
        self.barycentric = np.asarray(hits.barycentric)
        self.distance = np.asarray(hits.distance)
        found = np.isfinite(self.distance) & (self.triangle >= 0)
        self.triangle = np.where(found, self.triangle, 0)
        self.barycentric = np.where(found[:, None], self.barycentric, [1.0, 0.0, 0.0])
        #: (M,) how much each character vertex follows the head: 1 within reach, 0 beyond twice it
        self.weight = np.where(
            found, 1.0 - _smoothstep((self.distance - self.reach_mm) / self.reach_mm), 0.0
        )
        if not np.any(self.weight > 0):
            raise InputError(
                f"no vertex of the character lies within {2 * self.reach_mm:g} mm of the fitted "
                "head: fit the template to this character first, and select that fit"
            )

    @property
    def moving(self) -> np.ndarray:
        """(M,) bool: the character vertices that follow the head at all."""
        return self.weight > 0

    def offsets(self, head_offsets) -> np.ndarray:
        """(M,3): the character's offsets for the head's `head_offsets` (N,3), in the same
        frame and units."""
        d = validate.points("head offsets", head_offsets, rows=self.num_head_vertices, min_rows=1)
        corners = self.head_faces[self.triangle]
        moved = np.einsum("mk,mkd->md", self.barycentric, d[corners])
        return moved * self.weight[:, None]
