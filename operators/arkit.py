"""A person's own ARKit shape keys: the template's expression shapes (the ICT-FaceKit model's 57)
carried onto a fitted head by deformation transfer, under ARKit's 52 blendshape names.

ARKit names a side Left/Right where ICT writes _L/_R. Where ARKit has one shape for both sides
(cheekPuff, browInnerUp) it is ICT's two halves together. ICT has no tongue, so tongueOut is
missing: 51 of the 52. ICT's cheekRaiser and PupilDilate have no ARKit name and are left out.

Each shape is the template's expression (its neutral plus the component at full strength)
cloned onto the person's head by deformation transfer, as an expression of another person is
(expression.Cloner): the motion follows this head's shape, size and orientation.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError
from .expression import Cloner, head_level
from .template import Template, as_template

#: ARKit's blendshapes, in Apple's order.
ARKIT_NAMES = (
    "eyeBlinkLeft", "eyeLookDownLeft", "eyeLookInLeft", "eyeLookOutLeft", "eyeLookUpLeft",
    "eyeSquintLeft", "eyeWideLeft", "eyeBlinkRight", "eyeLookDownRight", "eyeLookInRight",
    "eyeLookOutRight", "eyeLookUpRight", "eyeSquintRight", "eyeWideRight", "jawForward",
    "jawLeft", "jawRight", "jawOpen", "mouthClose", "mouthFunnel", "mouthPucker", "mouthLeft",
    "mouthRight", "mouthSmileLeft", "mouthSmileRight", "mouthFrownLeft", "mouthFrownRight",
    "mouthDimpleLeft", "mouthDimpleRight", "mouthStretchLeft", "mouthStretchRight",
    "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper", "mouthPressLeft",
    "mouthPressRight", "mouthLowerDownLeft", "mouthLowerDownRight", "mouthUpperUpLeft",
    "mouthUpperUpRight", "browDownLeft", "browDownRight", "browInnerUp", "browOuterUpLeft",
    "browOuterUpRight", "cheekPuff", "cheekSquintLeft", "cheekSquintRight", "noseSneerLeft",
    "noseSneerRight", "tongueOut",
)  # fmt: skip


def arkit_sources(model_names) -> dict[str, tuple[str, ...]]:
    """ARKit name -> the model's components that make it (one, or a left and a right half)."""
    have = set(model_names)
    out = {}
    for name in ARKIT_NAMES:
        for side, suffix in (("Left", "_L"), ("Right", "_R")):
            if name.endswith(side) and name[: -len(side)] + suffix in have:
                out[name] = (name[: -len(side)] + suffix,)
                break
        else:
            if name in have:
                out[name] = (name,)
            elif f"{name}_L" in have and f"{name}_R" in have:
                out[name] = (f"{name}_L", f"{name}_R")
    return out


def arkit_shapes(head: np.ndarray, template: Template | str | None = None) -> dict[str, np.ndarray]:
    """The person's ARKit shapes: name -> (N,3) vertices of `head` (a fitted head of `template`,
    any frame, any level) making that expression at full strength. Missing ones are left out."""
    template = as_template(template)
    model = template.morphable_model()
    if model is None:
        raise InputError(
            f"the template {template.name} has no morphable model, so it has no expression "
            "shapes to carry"
        )
    level = head_level(template, head, "head")
    index = {n: k for k, (n, e) in enumerate(zip(model.names, model.is_expression)) if e}
    sources = arkit_sources(index)
    neutral = template.vertices
    subdivision = template.at(level).subdivision if level else None
    refine = (lambda v: np.asarray(subdivision.refine(v))) if level else (lambda v: v)
    source_neutral = refine(neutral)
    cloner = Cloner(head, template)
    shapes = {}
    for name, components in sources.items():
        delta = sum(model.basis[:, :, index[c]].astype(np.float64) for c in components)
        shapes[name] = cloner.clone(source_neutral, refine(neutral + delta))
    return shapes
