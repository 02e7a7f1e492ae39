"""Expressions as shape keys: a person's own expression on their fitted neutral, one expression
cloned onto another person, and every expression of every selected person onto every other.

Like the fit, each operator computes everything first and writes the keys in one step
(shape_keys.KeyWriter), so a failure leaves the objects as they were, and undo takes it back.
"""

import bpy
import numpy as np

from . import shape_keys
from .operators.errors import InputError, expected_errors
from .operators.expression import CLONE_METHODS, DEFAULT_CLONE, Cloner, motion_vectors
from .operators.template import DEFAULT_TEMPLATE, template_of
from .progress import WindowProgress

_ERRORS = expected_errors()
METHOD_ITEMS = [
    (
        "transfer",
        "Deformation transfer",
        "Each triangle's deformation applied to the target's own "
        "triangle: follows the target's shape and orientation (Sumner & Popovic 2004)",
    ),
    (
        "thesis",
        "Thesis",
        "Motion vectors scaled by the ratio of bounding boxes, then one Laplacian "
        "smoothing (thesis eq. 3.9-3.12)",
    ),
    (
        "offsets",
        "Offsets",
        "Motion vectors turned into the target's orientation and added as they are",
    ),
]
assert [i[0] for i in METHOD_ITEMS] == list(CLONE_METHODS)


def shared_template(context, objects):
    """The one template the heads were fitted to (recorded on them, else the scene's)."""
    return template_of(
        {o.name: o.get(shape_keys.TEMPLATE_PROPERTY) for o in objects},
        default=context.scene.mimic.template or DEFAULT_TEMPLATE,
    )


def method_property():
    """The cloning method, as an operator's or the scene's setting."""
    return bpy.props.EnumProperty(
        name="Method",
        items=METHOD_ITEMS,
        default=DEFAULT_CLONE,
        description="How an expression is put on another face",
    )


def intensity_property():
    """The factor on cloned motion, as an operator's or the scene's setting."""
    return bpy.props.FloatProperty(
        name="Intensity",
        default=1.0,
        soft_min=0.0,
        soft_max=2.0,
        description="A factor on the cloned motion: 0.5 is about a small smile made from a big "
        "one; above 1 exaggerates",
    )


class _CloneSettings:
    method: method_property()
    intensity: intensity_property()


class MIMIC_OT_add_expression_key(bpy.types.Operator):
    """Add the selected fitted expression of this person to the active fitted neutral as a shape
    key: its motion, stabilised on the still parts of the head"""

    bl_idname = "mimic.add_expression_key"
    bl_label = "Add Expression as Shape Key"
    bl_options = {"REGISTER", "UNDO"}

    name: bpy.props.StringProperty(
        name="Name",
        description="The shape key's name (default: the expression object's name "
        'without the person and " fitted")',
    )
    stabilise: bpy.props.BoolProperty(
        name="Stabilise",
        default=True,
        description="Align the expression onto the neutral over the still parts of the head "
        "first, so that a change of head pose is not taken as motion",
    )

    @classmethod
    def poll(cls, context):
        heads = shape_keys.head_objects(context)
        return len(heads) == 2 and heads[0] == context.active_object

    def execute(self, context):
        neutral_obj, expression_obj = shape_keys.head_objects(context)
        try:
            template = shared_template(context, [neutral_obj, expression_obj])
            neutral = shape_keys.neutral_vertices(neutral_obj)
            expression = shape_keys.world_vertices_in(
                neutral_obj, expression_obj, shape_keys.neutral_vertices(expression_obj)
            )
            mv = motion_vectors(neutral, expression, template, stabilise=self.stabilise)
            person = shape_keys.person_name(neutral_obj)
            name = self.name or shape_keys.expression_name(expression_obj, person)
            writer = shape_keys.KeyWriter()
            writer.add(
                neutral_obj,
                name,
                neutral + mv.vectors,
                {
                    "kind": "expression",
                    "person": person,
                    "from": expression_obj.name,
                    "stabilised": bool(self.stabilise),
                },
            )
            writer.commit()
        except _ERRORS as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        d = mv.as_dict()
        neutral_obj.active_shape_key_index = neutral_obj.data.shape_keys.key_blocks.find(name)
        self.report(
            {"INFO"},
            f"Added {name!r} to {neutral_obj.name}: motion median "
            f"{d['length_median']:.2f}, max {d['length_max']:.2f}; the head "
            f"turned {d['stabilisation']['rotation_deg']:.2f} degrees",
        )
        return {"FINISHED"}


class MIMIC_OT_clone_expression(bpy.types.Operator, _CloneSettings):
    """Put the active shape key of the selected person's head onto the active head (another
    person's fitted neutral) as a new shape key "<expression> from <person>\" """

    bl_idname = "mimic.clone_expression"
    bl_label = "Clone Expression"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        heads = shape_keys.head_objects(context)
        return (
            len(heads) == 2
            and heads[0] == context.active_object
            and shape_keys.active_key_name(heads[1]) is not None
        )

    def execute(self, context):
        target, source = shape_keys.head_objects(context)
        expression = shape_keys.active_key_name(source)
        try:
            template = shared_template(context, [target, source])
            source_expression, source_neutral = shape_keys.key_vertices(source, expression)
            cloner = Cloner(shape_keys.neutral_vertices(target), template)
            with WindowProgress(context, 1):
                out = cloner.clone(
                    source_neutral, source_expression, method=self.method, intensity=self.intensity
                )
            person = shape_keys.person_name(source)
            name = f"{expression} from {person}"
            writer = shape_keys.KeyWriter()
            writer.add(
                target,
                name,
                out,
                {
                    "kind": "clone",
                    "person": person,
                    "expression": expression,
                    "from": source.name,
                    "method": self.method,
                    "intensity": self.intensity,
                },
            )
            writer.commit()
        except _ERRORS as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        target.active_shape_key_index = target.data.shape_keys.key_blocks.find(name)
        moved = np.linalg.norm(out - cloner.target_neutral, axis=1)
        self.report(
            {"INFO"},
            f"Added {name!r} to {target.name} ({self.method}): motion median "
            f"{np.median(moved):.2f}, max {moved.max():.2f}",
        )
        return {"FINISHED"}


class MIMIC_OT_exchange_expressions(bpy.types.Operator, _CloneSettings):
    """Clone every expression of every selected person onto every other selected person's
    neutral (the thesis's figures 4.2-4.3, as shape keys)"""

    bl_idname = "mimic.exchange_expressions"
    bl_label = "Exchange All Expressions"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return len(shape_keys.head_objects(context)) >= 2

    def execute(self, context):
        heads = shape_keys.head_objects(context)
        try:
            template = shared_template(context, heads)
            people = {}
            for h in heads:
                person = shape_keys.person_name(h)
                if person in people:
                    raise InputError(
                        f"{people[person].name} and {h.name} are both {person}: "
                        "select one head per person"
                    )
                people[person] = h
            sources = {p: shape_keys.own_expressions(h) for p, h in people.items()}
            jobs = [(t, p, e) for t in people for p in people if p != t for e in sources[p]]
            if not jobs:
                raise InputError(
                    "none of the selected heads has an expression of its own: add "
                    "expressions as shape keys first"
                )
            writer = shape_keys.KeyWriter()
            with WindowProgress(context, len(jobs)) as progress:
                cloners, motion = {}, {}
                for t, p, e in jobs:
                    if t not in cloners:
                        cloners[t] = Cloner(shape_keys.neutral_vertices(people[t]), template)
                    if (p, e) not in motion:  # each expression stabilised once, for every target
                        se, sn = shape_keys.key_vertices(people[p], e)
                        motion[p, e] = (
                            sn,
                            motion_vectors(
                                sn, se, template, confine=self.method != "thesis"
                            ).vectors,
                        )
                    sn, mv = motion[p, e]
                    out = cloners[t].clone_motion(
                        sn, mv, method=self.method, intensity=self.intensity
                    )
                    writer.add(
                        people[t],
                        f"{e} from {p}",
                        out,
                        {
                            "kind": "clone",
                            "person": p,
                            "expression": e,
                            "from": people[p].name,
                            "method": self.method,
                            "intensity": self.intensity,
                        },
                    )
                    progress.step()
            writer.commit()
        except _ERRORS as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report(
            {"INFO"},
            f"Cloned {len(jobs)} expressions between {len(people)} people " f"({self.method})",
        )
        return {"FINISHED"}
