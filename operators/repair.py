"""The one owner of fold repair: a triangle of a fitted head turned over against the template is
taken out here, whichever stage made it (the morphable model's shape, the ICP, the snap).

The core does the work (native/include/mimic/fold_repair.h); this module decides what each fold
is measured against and which repair to try, and reports what changed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._native import core


@dataclass
class Repair:
    vertices: np.ndarray
    folded_before: int
    folded_after: int
    moved: int  #: vertices the repair changed

    @property
    def removed(self) -> int:
        return self.folded_before - self.folded_after


def repair_folds(vertices: np.ndarray, reference) -> Repair:
    """Folds of `vertices` against `reference` (a TemplateLevel at their level: its rest shape
    and connectivity) taken out by the least change first: the corners of each fold moved one
    at a time, then the folds they leave opened where they are (open_folds), and only for what
    is left the displacement around them made smooth and the reference's own shape copied in
    (native fold_repair.h, unfold's keep_motion). That order was made for a head that is the
    reference in motion, where a copy of the neutral's shape would put a smile's mouth corner
    back where it was at rest; measured on heads fitted from the generic head, it does as well
    there too (docs/fidelity.md, item 9), so every repair of a fit takes it."""
    uf = core.unfold(vertices, reference.rest, reference.topology, keep_motion=True)
    return Repair(
        np.asarray(uf.vertices), int(uf.folded_before), int(uf.folded_after), int(np.sum(uf.moved))
    )


def repair_after_snap(unsnapped: np.ndarray, snapped: np.ndarray, reference, clock) -> Repair:
    """Folds of a snapped head taken out. Folds the plain repair leaves were usually made by the
    snap, where the scan's surface creases or ends: there the head goes back to where the ICP
    left it (`unsnapped`), and the rest is repaired again; whichever leaves fewer folds wins."""
    first = clock("unfold", repair_folds, snapped, reference)
    if first.folded_after == 0:
        return first
    kept = clock(
        "snap_folds",
        core.keep_unfolded_at_folds,
        unsnapped,
        snapped,
        reference.rest,
        reference.topology,
    )
    again = clock("unfold", repair_folds, np.asarray(kept), reference)
    return again if again.folded_after < first.folded_after else first
