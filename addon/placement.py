"""Interactive landmark placement: the state of one session, apart from Blender's event loop so
that it can be driven (and tested) without a window. The modal operator in ops.py feeds it
clicks as rays; each hit snaps to the scan's surface. With mirroring on, each pick also places
its partner across the face's midline (snapped to the scan), once the picks fix the midline, and
the session then skips the partners it placed."""

import bpy
import numpy as np
from mathutils import Vector

from . import landmark_objects
from .operators.landmarks import Landmarks
from .operators.registration import mirrored_landmarks


class PlacementSession:
    """Steps through `names`; `place(origin, direction)` snaps the current landmark onto the
    scan where the ray (world space) meets it and moves on to the next."""

    def __init__(self, scan, names, anatomy=None, template=None, mirror=False):
        if not names:
            raise ValueError("no landmarks to place")
        self.scan = scan
        self.names = list(names)
        self.anatomy = dict(anatomy or {})
        self.template = template
        self.mirror = bool(mirror) and template is not None
        #: the names this session placed by mirroring a pick (skipped when reached)
        self.mirrored = set()
        self.index = 0
        # What was there before, to restore on cancel: name -> scan-space position or None.
        self.before = {
            e[landmark_objects.PROPERTY]: tuple(e.location)
            for e in landmark_objects.landmark_empties(scan)
        }
        self.placed = {}

    @property
    def done(self) -> bool:
        return self.index >= len(self.names)

    @property
    def current(self) -> str | None:
        return None if self.done else self.names[self.index]

    def prompt(self) -> str:
        if self.done:
            return f"All {len(self.names)} landmarks placed: Enter to finish"
        name = self.current
        what = self.anatomy.get(name, "")
        mirror = ""
        if self.template is not None:
            mirror = f", M mirror {'on' if self.mirror else 'off'}"
        return (
            f"Landmark {self.index + 1}/{len(self.names)}: {name}"
            + (f" ({what})" if what else "")
            + f"  |  click it on the scan, S skip, Backspace back{mirror}, Enter done, Esc cancel"
        )

    def snap(self, origin, direction):
        """Where a world-space ray first meets the scan, in the scan's own coordinates (or None)."""
        inv = self.scan.matrix_world.inverted()
        o = inv @ Vector(origin)
        d = (inv.to_3x3() @ Vector(direction)).normalized()
        hit, location, _normal, _face = self.scan.ray_cast(o, d)
        return tuple(location) if hit else None

    def place(self, origin, direction) -> bool:
        """Snaps the current landmark to the scan along the ray; False if the ray misses."""
        if self.done:
            return False
        p = self.snap(origin, direction)
        if p is None:
            return False
        name = self.current
        landmark_objects.set_landmark(self.scan, name, p, self.anatomy.get(name, ""))
        self.placed[name] = p
        self.mirrored.discard(name)
        self.index += 1
        if self.mirror:
            self.place_mirrored()
        self._skip_mirrored()
        return True

    def place_mirrored(self) -> list:
        """Places, snapped to the scan, the partners of the session's own picks that are still
        to come and not placed; returns their names. Nothing while the picks do not fix the
        face's midline yet (see registration.mirrored_landmarks)."""
        picked = [n for n in self.placed if n not in self.mirrored]
        if not picked:
            return []
        lm = Landmarks(picked, np.array([self.placed[n] for n in picked], np.float64))
        ahead = set(self.names[self.index :])
        made = []
        for name, point in mirrored_landmarks(lm, self.template).items():
            if name not in ahead or name in self.placed:
                continue
            found, location, _normal, _face = self.scan.closest_point_on_mesh(Vector(point))
            if not found:
                continue
            p = tuple(location)
            landmark_objects.set_landmark(self.scan, name, p, self.anatomy.get(name, ""))
            self.placed[name] = p
            self.mirrored.add(name)
            made.append(name)
        return made

    def toggle_mirror(self) -> None:
        if self.template is not None:
            self.mirror = not self.mirror
            if self.mirror:
                self.place_mirrored()
                self._skip_mirrored()

    def _skip_mirrored(self) -> None:
        while not self.done and self.current in self.mirrored:
            self.index += 1

    def skip(self) -> None:
        if not self.done:
            self.index += 1
            self._skip_mirrored()

    def back(self) -> None:
        if self.index > 0:
            self.index -= 1

    def picture(self, width: float, height: float) -> dict:
        """The template's face seen from the front, fitted into width x height pixels (origin at
        the bottom left), with this set's landmarks: {"face": (P,2), "to place": (Q,2),
        "placed": (R,2), "current": (2,) or None}."""
        t = self.template
        if t is None:
            return {}
        face = t.vertices[t.regions["face"]] if "face" in t.regions else t.vertices
        face = face[face[:, 2] > np.percentile(face[:, 2], 15)][::3]  # the front, thinned
        lo, hi = face[:, :2].min(axis=0), face[:, :2].max(axis=0)
        scale = min(width / (hi[0] - lo[0]), height / (hi[1] - lo[1]))
        offset = (np.array([width, height]) - scale * (hi - lo)) / 2

        def xy(points):
            return (np.asarray(points)[:, :2] - lo) * scale + offset

        known = [n for n in self.names if n in t.landmark_names]
        at = dict(zip(known, xy(t.landmark_positions(known)))) if known else {}
        return {
            "face": xy(face),
            "to place": np.array([at[n] for n in known if n not in self.placed]).reshape(-1, 2),
            "placed": np.array([at[n] for n in known if n in self.placed]).reshape(-1, 2),
            "current": at.get(self.current),
        }

    def cancel(self) -> None:
        """Puts every landmark of this session back where it was (removing new ones)."""
        for e in list(landmark_objects.landmark_empties(self.scan)):
            name = e[landmark_objects.PROPERTY]
            if name in self.placed:
                if name in self.before:
                    e.location = Vector(self.before[name])
                else:
                    bpy.data.objects.remove(e)
        self.placed.clear()
        self.mirrored.clear()
