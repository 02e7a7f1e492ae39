"""Interactive landmark placement: the state of one session, apart from Blender's event loop so
that it can be driven (and tested) without a window. The modal operator in ops.py feeds it
clicks as rays; each hit snaps to the scan's surface."""

import bpy
from mathutils import Vector

from . import landmark_objects


class PlacementSession:
    """Steps through `names`; `place(origin, direction)` snaps the current landmark onto the
    scan where the ray (world space) meets it and moves on to the next."""

    def __init__(self, scan, names, anatomy=None):
        if not names:
            raise ValueError("no landmarks to place")
        self.scan = scan
        self.names = list(names)
        self.anatomy = dict(anatomy or {})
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
        return (
            f"Landmark {self.index + 1}/{len(self.names)}: {name}"
            + (f" ({what})" if what else "")
            + "  |  click it on the scan, S skip, Backspace back, Enter done, Esc cancel"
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
        self.index += 1
        return True

    def skip(self) -> None:
        if not self.done:
            self.index += 1

    def back(self) -> None:
        if self.index > 0:
            self.index -= 1

    def cancel(self) -> None:
        """Puts every landmark of this session back where it was (removing new ones)."""
        for e in landmark_objects.landmark_empties(self.scan):
            name = e[landmark_objects.PROPERTY]
            if name in self.placed:
                if name in self.before:
                    e.location = Vector(self.before[name])
                else:
                    bpy.data.objects.remove(e)
        self.placed.clear()
