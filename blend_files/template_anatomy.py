"""The anatomy of the ICT skin template, built from its iBUG-68 landmarks and its geometry:
extra feature points (128 in all, after thesis fig. 3.6), the 13-point registration subset,
regions (analysis mask, fitted region, border, rigid parts, facial muscles), and the left/right
mirror map. Used by build_template.py; needs the built native module (for ray casts and k-d
trees).

Template space: millimetres, +Y up, face toward +Z, +X toward the subject's left. "_L" and "_R"
are the subject's left and right.
"""

from __future__ import annotations

import numpy as np

from mimic import _core
from mimic.operators.template import scanner_visible

# MPEG-4 feature points that the iBUG 68 carry: eye corners (3.7, 3.11, 3.8, 3.12), nose tip
# (9.3), nose base (9.15), nostrils (9.1, 9.2), mouth corners (8.3, 8.4), lip midpoints (8.1,
# 8.2) and the chin (2.1). The thesis registers with 13 such points.
REGISTRATION13 = ["ibug68_%02d" % k for k in (36, 39, 42, 45, 30, 33, 31, 35, 48, 54, 51, 57, 8)]


class Anatomy:
    def __init__(self, vertices: np.ndarray, faces: np.ndarray, ibug_ids: list[int], face_end: int):
        self.v = vertices
        self.f = faces
        self.n = np.asarray(_core.vertex_normals(vertices, faces))
        self.ibug = vertices[ibug_ids]
        self.face_end = face_end
        self.visible = scanner_visible(vertices, faces)
        self.tree = _core.KdTree(vertices)
        self.visible_ids = np.where(self.visible)[0]
        self.visible_tree = _core.KdTree(vertices[self.visible_ids])
        self.topology = _core.MeshTopology(len(vertices), faces)

    def P(self, k: int) -> np.ndarray:
        return self.ibug[k]

    def on_surface(self, p, visible_only=True) -> int:
        """The template vertex nearest to a constructed point (a visible one by default)."""
        p = np.asarray(p, np.float64).reshape(1, 3)
        if visible_only:
            i, _ = self.visible_tree.nearest(p)
            return int(self.visible_ids[int(np.asarray(i)[0])])
        i, _ = self.tree.nearest(p)
        return int(np.asarray(i)[0])

    def mirror_map(self) -> np.ndarray:
        """For each vertex, the vertex nearest to its mirror image across x = 0."""
        idx, _ = self.tree.nearest(self.v * np.array([-1.0, 1.0, 1.0]))
        return np.asarray(idx, np.int64)

    # -- feature points ------------------------------------------------------------------------

    def feature_points(self) -> list[tuple[str, int, str]]:
        """(name, vertex, anatomy) of the 60 points that bring the iBUG 68 to 128."""
        P = self.P
        out: list[tuple[str, int, str]] = []

        def add(name, p, what, visible_only=True):
            out.append((name, self.on_surface(p, visible_only), what))

        def pair(name, p_right, what):
            """A point on the subject's right (x < 0) and its mirror on the left."""
            p_right = np.asarray(p_right, np.float64)
            add(name + "_R", p_right, what + ", right")
            add(name + "_L", p_right * [-1, 1, 1], what + ", left")

        brow_top = max(P(k)[1] for k in range(17, 27))
        # Face contour above the jaw line: temples and the hairline around the forehead.
        pair(
            "contour_temple_low",
            [P(0)[0] + 1.0, P(0)[1] + 10.0, P(0)[2] + 8.0],
            "face contour, temple, level with the eye's upper lid",
        )
        pair(
            "contour_temple_high",
            [P(17)[0] - 4.0, brow_top + 8.0, P(17)[2] - 8.0],
            "face contour, temple above the brow's outer end",
        )
        pair(
            "contour_forehead",
            [0.7 * P(17)[0], brow_top + 30.0, P(18)[2] - 12.0],
            "face contour, corner of the forehead at the hairline",
        )
        pair(
            "contour_forehead_mid",
            [0.35 * P(17)[0], brow_top + 38.0, P(20)[2] - 6.0],
            "face contour, hairline above the brow's peak",
        )
        add(
            "contour_forehead_top",
            [0.0, brow_top + 42.0, P(27)[2] - 4.0],
            "face contour, hairline at the midline (trichion)",
        )
        # Forehead and between the brows.
        add("forehead_centre", [0.0, brow_top + 20.0, P(27)[2]], "forehead, centre (metopion)")
        pair(
            "forehead_mid", [P(19)[0], brow_top + 18.0, P(19)[2]], "forehead above the brow's peak"
        )
        pair(
            "forehead_temple",
            [P(17)[0] + 6.0, brow_top + 14.0, P(17)[2]],
            "forehead at the temple line",
        )
        add(
            "glabella",
            [0.0, (P(21)[1] + P(27)[1]) / 2 + 4.0, P(27)[2] + 2.0],
            "glabella, between the brows",
        )
        # Ears: the helix's highest and outermost points, the tragus, the lobe.
        for side, sign in (("R", -1.0), ("L", 1.0)):
            ear = self._ear(sign)
            e = self.v[ear]
            top, lobe = ear[np.argmax(e[:, 1])], ear[np.argmin(e[:, 1])]
            outer = ear[np.argmax(sign * e[:, 0])]
            # The tragus: the front of the ear canal, just behind the jaw contour's upper end.
            jaw_end = P(0) if sign < 0 else P(16)
            tragus = self.on_surface(jaw_end + [sign * 4.0, -6.0, -14.0], visible_only=False)
            sidename = "right" if sign < 0 else "left"
            out += [
                (
                    f"ear_helix_top_{side}",
                    int(top),
                    f"ear, top of the helix (superaurale), {sidename}",
                ),
                (
                    f"ear_helix_outer_{side}",
                    int(outer),
                    f"ear, outermost point of the helix, {sidename}",
                ),
                (f"ear_tragus_{side}", int(tragus), f"ear, tragus, {sidename}"),
                (f"ear_lobe_{side}", int(lobe), f"ear, bottom of the lobe (subaurale), {sidename}"),
            ]
        # Neck.
        chin = P(8)
        add("neck_front", [0.0, chin[1] - 35.0, chin[2] - 45.0], "neck, front, below the chin")
        add("neck_throat", [0.0, chin[1] - 65.0, chin[2] - 62.0], "neck, throat (over the larynx)")
        add("neck_base", [0.0, chin[1] - 88.0, chin[2] - 68.0], "neck, low, above the sternum")
        pair("neck_front_side", [-28.0, chin[1] - 50.0, chin[2] - 60.0], "neck, front side")
        # Cheeks and chin.
        pair(
            "cheekbone",
            [P(0)[0] + 14.0, P(41)[1] - 12.0, P(36)[2] - 6.0],
            "cheekbone (zygomatic prominence)",
        )
        pair("cheek_mid", [(P(31)[0] + P(2)[0]) / 2, P(31)[1] - 2.0, 100.0], "middle of the cheek")
        pair(
            "cheek_low",
            [(P(48)[0] + P(4)[0]) / 2 - 2.0, P(48)[1] - 6.0, 85.0],
            "lower cheek, over the buccinator",
        )
        add(
            "chin_point",
            [0.0, (P(57)[1] + P(8)[1]) / 2 - 4.0, 118.0],
            "chin, most prominent point (pogonion)",
        )
        add("chin_crease", [0.0, P(57)[1] - 13.0, 116.0], "chin, mentolabial groove")
        # Nose.
        pair("nose_ala", [P(31)[0] - 4.0, P(31)[1] + 5.0, P(31)[2] - 4.0], "nose, alar crest")
        pair(
            "nose_bridge_side",
            [-7.0, (P(27)[1] + P(28)[1]) / 2, P(28)[2] - 6.0],
            "nose, side of the bridge",
        )
        # Eyes: the upper lid crease and the infraorbital rim.
        pair(
            "eye_lid_crease",
            [(P(37)[0] + P(38)[0]) / 2, P(38)[1] + 6.0, P(38)[2] - 1.0],
            "upper eyelid crease",
        )
        pair(
            "eye_infraorbital",
            [(P(40)[0] + P(41)[0]) / 2, P(40)[1] - 10.0, P(40)[2] + 1.0],
            "infraorbital rim, below the eye",
        )
        # The upper-lip region (7 points just over the upper lip) and the lower-lip region
        # (9 points along the curve under the lower lip, toward the jaw), thesis fig. 3.6.
        for k, x in enumerate(np.linspace(P(48)[0], P(54)[0], 7)):
            top = np.interp(
                x,
                [P(48)[0], P(50)[0], P(51)[0], P(52)[0], P(54)[0]],
                [P(48)[1], P(50)[1], P(51)[1], P(52)[1], P(54)[1]],
            )
            add(
                f"upper_lip_region_{k + 1}",
                [x, top + 7.0, 112.0],
                f"upper-lip region, {k + 1} of 7 from the right mouth corner",
            )
        for k, t in enumerate(np.linspace(-1.0, 1.0, 9)):
            x = t * (abs(P(48)[0]) + 9.0)
            y = P(57)[1] - 7.0 + 14.0 * t * t
            add(
                f"lower_lip_region_{k + 1}",
                [x, y, 112.0],
                f"lower-lip region, {k + 1} of 9 from the right, under the lower lip",
            )
        return out

    def _ear(self, sign: float) -> np.ndarray:
        """Vertices of one ear: those behind the jaw contour's upper end that stand out from the
        side of the head."""
        v = self.v
        jaw_end = self.P(0) if sign < 0 else self.P(16)
        centre = jaw_end + [sign * 12.0, -14.0, -45.0]
        near = np.linalg.norm(v - centre, axis=1) < 30.0
        out = sign * v[:, 0] > abs(jaw_end[0]) + 2.5
        return np.where(near & out)[0]

    # -- regions -------------------------------------------------------------------------------

    def capsule(self, a, b, radius) -> np.ndarray:
        """Vertices within `radius` of the segment a-b that face forward-ish (not the back of
        the head)."""
        a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
        ab = b - a
        t = np.clip(((self.v - a) @ ab) / (ab @ ab), 0.0, 1.0)
        d = np.linalg.norm(self.v - (a + t[:, None] * ab), axis=1)
        return (d < radius) & (self.n[:, 2] > -0.3)

    def regions(self, mirror: np.ndarray) -> dict[str, tuple[np.ndarray, str]]:
        P = self.P
        v = self.v
        n = len(v)
        face = np.zeros(n, bool)
        face[: self.face_end] = True
        brow_top = max(P(k)[1] for k in range(17, 27))
        out: dict[str, tuple[np.ndarray, str]] = {}
        out["face"] = (face, "ICT's face area, vertices 0-9408 (fidelity is measured here)")
        out["analysis"] = (
            face & (v[:, 1] < brow_top + 25.0),
            "the analysis mask: the face without the upper forehead (thesis 4.3.1)",
        )
        out["fitted"] = (
            self.visible,
            "what a front scan covers: vertices a cylindrical scanner sees; they take "
            "data when fitting",
        )
        ring = np.asarray(_core.border_ring(self.topology, self.visible, 2))
        out["border"] = (ring, "the ring where the fitted region meets the generic head (2 wide)")

        def sym(name, right, what):
            right = right & (v[:, 0] < 0.5)
            out[name + "_R"] = (right, what + ", right")
            out[name + "_L"] = (right[mirror], what + ", left")

        # Rigid parts that stay still during expressions.
        forehead = (
            face & (v[:, 1] > brow_top + 12.0) & (np.abs(v[:, 0]) < 45.0) & (self.n[:, 2] > 0.3)
        )
        out["rigid_forehead"] = (forehead, "rigid: the forehead above the brows' reach")
        bridge = self.capsule(P(27) + [0, 4, -2], P(28), 9.0) & face
        out["rigid_nose_bridge"] = (bridge, "rigid: the nose bridge between the eyes")
        ears = np.zeros(n, bool)
        for sign in (-1.0, 1.0):
            ears[self._ear(sign)] = True
        out["rigid_ears"] = (ears, "rigid: the ears")
        out["rigid"] = (forehead | bridge | ears, "every rigid part (forehead, nose bridge, ears)")
        out["upper_face"] = (
            self.visible & (v[:, 1] > P(33)[1]),
            "the scanned head above the base of the nose, out of the mouth's "
            "and the jaw's reach: expressions are stabilised on it",
        )
        # Muscles (thesis 4.4, table 2.3), each from its origin to its insertion.
        # An ellipse around the mouth: up to just under the nose, down most of the way to the
        # chin's crease, and a little past the mouth corners.
        mouth_c = (P(51) + P(57)) / 2
        half_w = (P(54)[0] - P(48)[0]) / 2 + 9.0
        up = P(33)[1] - mouth_c[1] - 3.0
        down = (mouth_c[1] - P(8)[1]) * 0.55
        dx = (v[:, 0] - mouth_c[0]) / half_w
        dy = (v[:, 1] - mouth_c[1]) / np.where(v[:, 1] > mouth_c[1], up, down)
        oris = (dx**2 + dy**2 < 1.0) & face & (v[:, 2] > mouth_c[2] - 30.0)
        sym("orbicularis_oris", oris, "orbicularis oris, the ring of the lips")
        cheekbone = [P(0)[0] + 14.0, P(41)[1] - 14.0, P(36)[2] - 8.0]
        sym(
            "zygomaticus_major",
            self.capsule(cheekbone, P(48) + [-2.0, 1.0, -2.0], 7.0) & face,
            "zygomaticus major, from the cheekbone to the mouth corner",
        )
        zmin_origin = [P(41)[0] - 4.0, P(41)[1] - 16.0, P(41)[2] - 2.0]
        sym(
            "zygomaticus_minor",
            self.capsule(zmin_origin, P(49) + [-4.0, 4.0, -1.0], 5.0) & face,
            "zygomaticus minor, from below the eye to the upper lip",
        )
        angle = P(4) + [2.0, -2.0, -12.0]
        arch = [P(0)[0] + 6.0, P(41)[1] - 20.0, P(0)[2] + 12.0]
        sym(
            "masseter",
            self.capsule(angle, arch, 17.0) & face & (v[:, 0] < P(2)[0] + 22.0),
            "masseter, over the angle of the jaw up to the cheekbone's arch",
        )
        sym(
            "depressor_anguli_oris",
            self.capsule(P(48) + [-1.0, -4.0, -1.0], P(6) + [4.0, 4.0, 2.0], 6.5) & face,
            "depressor anguli oris, from the mouth corner down to the jaw line",
        )
        eye_c = np.mean([P(k) for k in range(36, 42)], axis=0)  # the right eye
        ex = (v[:, 0] - eye_c[0]) / 24.0
        ey = (v[:, 1] - eye_c[1]) / 19.0
        oculi = (ex**2 + ey**2 < 1.0) & face & (v[:, 2] > eye_c[2] - 25.0)
        sym("orbicularis_oculi", oculi, "orbicularis oculi, the ring around the eye")
        frontalis = (
            face
            & (v[:, 1] > brow_top - 4.0)
            & (v[:, 1] < brow_top + 48.0)
            & (np.abs(v[:, 0]) > 3.0)
            & (np.abs(v[:, 0]) < 52.0)
            & (self.n[:, 2] > 0.2)
        )
        sym("frontalis", frontalis, "frontalis, the forehead above the brow")
        return out
