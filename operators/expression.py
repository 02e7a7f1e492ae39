"""Expressions between fitted heads (thesis 3.2): motion vectors of one person's expression, and
cloning them onto another person's neutral face.

Inputs are fitted heads on one template (any frame each, any head pose); the functions find the
template's subdivision level from the vertex count, stabilise the expression on the still parts
of the head, keep its motion to the face, and bring one person's motion into the other's
orientation before transferring.

Methods of cloning:
- ``transfer`` (default): deformation transfer (Sumner & Popović 2004) in its gradient form. Each
  triangle's deformation is applied to the target's own triangle, so motion follows the target's
  shape, size and orientation rather than being copied as offsets; a weak pull toward the
  source's motion keeps it from drifting far from the still parts it is anchored on. One
  factorisation per target.
- ``thesis``: eq. 3.9-3.12, the motion vectors scaled per axis by the ratio of the target's
  bounding box to the source's, then one Laplacian smoothing.
- ``offsets``: the motion vectors rotated into the target's orientation and added, unscaled (a
  baseline: what the thesis does without its scaling and smoothing).
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field

import numpy as np

from . import validate
from ._native import core
from .errors import InputError
from .template import Template, as_template, load_template

CLONE_METHODS = ("transfer", "thesis", "offsets")
DEFAULT_CLONE = "transfer"
#: The regions an expression is stabilised on (robustly: what moves loses its weight). The
#: template's rigid parts alone (forehead, nose bridge, ears) are too few and not still enough:
#: the ears and the forehead move a little with a smile. The whole scanned head above the base of
#: the nose, reweighted, gives the smallest errors (docs/architecture.md); the mouth and the jaw
#: are never used.
RIGID_REGIONS = ("upper_face",)
FALLBACK_REGIONS = ("rigid",)
#: Where expressions move the head: motion is kept whole on the face and on the parts it is
#: stabilised on (so that stabilising a confined expression again changes nothing), and dies
#: out over CONFINE_FALLOFF mm beyond (harmonically, see confine_motion). A smile moves nothing far
#: outside the face; there the fits' own noise and the stabilisation's small error alone would
#: move the back of the head, which is the lever's far end.
CONFINE_REGIONS = ("face",) + RIGID_REGIONS
CONFINE_FALLOFF = 30.0


def head_level(template: Template, vertices: np.ndarray, name: str = "head") -> int:
    """The subdivision level of `template` that has as many vertices as `vertices`."""
    n = len(vertices)
    counts = template.vertex_counts()
    if n in counts:
        return counts.index(n)
    counts = ", ".join(str(c) for c in counts[:3])
    raise InputError(
        f"`{name}` has {n} vertices, which is no subdivision of template "
        f"{template.name} ({counts}, ...): was it fitted to another template?"
    )


def _check_pair(a: np.ndarray, b: np.ndarray, name_a: str, name_b: str) -> None:
    if a.shape != b.shape:
        raise InputError(
            f"`{name_a}` has {len(a)} vertices and `{name_b}` {len(b)}: they must "
            "share one mesh (fitted to the same template at the same level)"
        )


def _rigid_mask(template: Template, level: int, regions) -> np.ndarray:
    names = [regions] if isinstance(regions, str) else list(regions)
    present = [r for r in names if r in template.regions]
    if not present and tuple(names) == RIGID_REGIONS:
        present = [r for r in FALLBACK_REGIONS if r in template.regions]
    if not present:
        raise InputError(
            f"template {template.name} has none of the regions {', '.join(names)} "
            "to stabilise expressions on"
        )
    mask = np.zeros(template.at(level).subdivision.num_refined_vertices, bool)
    for r in present:
        mask |= template.at(level).region(r)
    if "fitted" in template.regions:
        mask &= template.at(level).region("fitted")
    # A refined head's first vertices are the template's own, spread over the same parts: they
    # set the pose as well as all of them would, sixteen times faster at level 2.
    mask[template.num_vertices :] = False
    return mask


@dataclass
class MotionResult:
    vectors: np.ndarray  #: (N,3) expression - neutral, in the neutral's frame
    unstabilised: np.ndarray  #: (N,3) the plain subtraction, for comparison
    stabilisation: object  #: core.SimilarityTransform applied to the expression
    level: int
    template: str

    def as_dict(self) -> dict:
        length = np.linalg.norm(self.vectors, axis=1)
        diff = np.linalg.norm(self.vectors - self.unstabilised, axis=1)
        t = self.stabilisation
        angle = float(
            np.degrees(np.arccos(np.clip((np.trace(np.asarray(t.rotation)) - 1) / 2, -1, 1)))
        )
        return {
            "template": self.template,
            "level": self.level,
            "vertices": int(len(length)),
            "length_median": float(np.median(length)),
            "length_p95": float(np.percentile(length, 95)),
            "length_max": float(length.max()),
            "stabilisation": {
                "rotation_deg": angle,
                "translation": np.asarray(t.translation).tolist(),
            },
            "unstabilised_difference_median": float(np.median(diff)),
            "unstabilised_difference_p95": float(np.percentile(diff, 95)),
        }


def confine_motion(template: Template, level: int, motion: np.ndarray) -> np.ndarray:
    """`motion` kept on CONFINE_REGIONS, zero CONFINE_FALLOFF mm beyond them, and harmonic
    between (it dies out smoothly from the face's border). Confining twice is confining once,
    so an expression read back from a shape key clones as the fitted one does."""
    present = [r for r in CONFINE_REGIONS if r in template.regions]
    if not present:
        return motion
    extension, far = template.at(level).extension(present, CONFINE_FALLOFF)
    m = np.array(motion, np.float64)
    m[far] = 0.0
    return np.asarray(extension.apply(m))


def motion_vectors(
    neutral,
    expression,
    template: Template | None = None,
    *,
    stabilise: bool = True,
    confine: bool = True,
    rigid_regions=RIGID_REGIONS,
) -> MotionResult:
    """MV = expression - neutral (eq. 3.8) for two fitted heads of one person, in the neutral's
    frame. With `stabilise`, the expression is first aligned rigidly onto the neutral over the
    still parts of the head, so that head pose is not motion. With `confine`, motion fades out
    beyond the face (see CONFINE_REGIONS), so that what an expression does not move stays put."""
    template = as_template(template)
    n = validate.points("neutral", neutral)
    e = validate.points("expression", expression)
    _check_pair(n, e, "neutral", "expression")
    level = head_level(template, n, "neutral")
    rigid = _rigid_mask(template, level, rigid_regions)
    try:
        mv = core.motion_vectors(n, e, rigid, stabilise)
    except ValueError as err:
        raise InputError(f"motion vectors: {err}") from None
    vectors = np.asarray(mv.vectors)
    if confine:
        vectors = confine_motion(template, level, vectors)
    return MotionResult(vectors, e - n, mv.stabilisation, level, template.name)


def motion_file(mv: MotionResult) -> bytes:
    """The .npz file of motion vectors that ``./mimic expression`` and the batch write:
    `motion_vectors` (N,3) in the neutral's frame, `unstabilised`, the `stabilisation` matrix,
    the `template` and the subdivision `level`."""
    buffer = io.BytesIO()
    np.savez_compressed(
        buffer,
        motion_vectors=mv.vectors,
        unstabilised=mv.unstabilised,
        stabilisation=np.asarray(mv.stabilisation.matrix()),
        template=mv.template,
        level=mv.level,
    )
    return buffer.getvalue()


@dataclass
class Cloner:
    """Clones expressions onto one target neutral. The target's deformation-transfer system is
    factorised on first use and reused for every expression."""

    target_neutral: np.ndarray
    template: Template = field(default_factory=load_template)
    rigid_regions: tuple = RIGID_REGIONS
    #: Where deformation transfer holds the target to its neutral: the template's rigid parts
    #: (forehead, nose bridge, ears). Holding the whole upper face instead would also hold a
    #: squinting eye still, which raised the clones' error (docs/architecture.md).
    anchor_regions: tuple = ("rigid",)
    #: Deformation transfer's weak pull of each vertex toward the source's motion (rotated and
    #: scaled into the target), relative to the Laplacian: gradients set the shape of the
    #: motion on the target's own triangles, this keeps it from drifting far from the anchors; much
    #: stronger and the transfer becomes the plain offsets (docs/architecture.md).
    motion_weight: float = 0.03

    def __post_init__(self):
        self.template = as_template(self.template)
        self.target_neutral = validate.points("target_neutral", self.target_neutral)
        self.level = head_level(self.template, self.target_neutral, "target_neutral")
        self.rigid = _rigid_mask(self.template, self.level, self.rigid_regions)
        self.anchors = _rigid_mask(self.template, self.level, self.anchor_regions)
        self.motion_weight = validate.scalar("motion_weight", self.motion_weight, nonnegative=True)
        self._transfer = None
        self._to_head = None

    def _solver(self):
        if self._transfer is None:
            faces = np.asarray(self.template.at(self.level).subdivision.refined_faces)
            self._transfer = core.DeformationTransfer(
                self.target_neutral, faces, self.anchors, 1.0, self.motion_weight
            )
        return self._transfer

    def _head_axes(self) -> np.ndarray:
        """The rotation that turns the target into the template's orientation."""
        if self._to_head is None:
            rest = self.template.at(self.level).rest
            t = core.align_on_region(self.target_neutral, rest, self.rigid, False)
            self._to_head = np.asarray(t.rotation)
        return self._to_head

    def prepare(self) -> None:
        """Factorises the target's system now (it is otherwise done by the first clone)."""
        self._solver()

    def clone(
        self,
        source_neutral,
        source_expression,
        *,
        method: str = DEFAULT_CLONE,
        intensity: float = 1.0,
    ) -> np.ndarray:
        """The target neutral with the source person's expression, in the target's frame."""
        method = validate.choice("method", method, CLONE_METHODS)
        _check_pair(
            validate.points("source_neutral", source_neutral),
            validate.points("source_expression", source_expression),
            "source_neutral",
            "source_expression",
        )
        # The source's expression stabilised on its neutral; confined to the face, except for
        # the thesis, which moves the whole head.
        mv = motion_vectors(
            source_neutral,
            source_expression,
            self.template,
            confine=method != "thesis",
            rigid_regions=self.rigid_regions,
        )
        return self.clone_motion(source_neutral, mv.vectors, method=method, intensity=intensity)

    def clone_motion(
        self, source_neutral, motion, *, method: str = DEFAULT_CLONE, intensity: float = 1.0
    ) -> np.ndarray:
        """Like clone, from the source's motion vectors as motion_vectors gives them (stabilised,
        in the source neutral's frame), for cloning one expression onto many targets."""
        method = validate.choice("method", method, CLONE_METHODS)
        intensity = validate.scalar("intensity", intensity)
        sn = validate.points("source_neutral", source_neutral)
        mv = validate.points("motion", motion)
        _check_pair(sn, mv, "source_neutral", "motion")
        _check_pair(sn, self.target_neutral, "source_neutral", "target_neutral")
        # Both turned into the target's orientation (a similarity over the still parts of two
        # different people).
        to_target = core.align_on_region(sn, self.target_neutral, self.rigid, True)
        rotation = np.asarray(to_target.rotation)
        moved = mv @ rotation.T
        if method == "offsets":
            return self.target_neutral + intensity * moved
        if method == "thesis":
            # The boxes of the target and of the source expression in its own size (eq. 3.10),
            # measured along the head's own axes (the template's: across, up, forward), so that
            # the result does not depend on the frame the heads come in.
            to_head = self._head_axes()
            source = (sn + mv) @ rotation.T
            topo = self.template.at(self.level).topology
            out = core.clone_thesis(
                self.target_neutral @ to_head.T,
                moved @ to_head.T,
                source @ to_head.T,
                topo,
                intensity,
                0.5,
            )
            return np.asarray(out) @ to_head
        sn_t = np.asarray(to_target.apply(sn))
        return np.asarray(self._solver().transfer(sn_t, sn_t + moved * to_target.scale, intensity))


def clone(
    source_neutral,
    source_expression,
    target_neutral,
    template: Template | None = None,
    *,
    method: str = DEFAULT_CLONE,
    intensity: float = 1.0,
) -> np.ndarray:
    """One clone: `Cloner(target_neutral).clone(...)`. Keep a Cloner to clone several
    expressions onto one target without factorising again."""
    return Cloner(target_neutral, as_template(template)).clone(
        source_neutral, source_expression, method=method, intensity=intensity
    )
