"""Expressions as shape keys: a person's own expression on their fitted neutral, one expression
cloned onto another person, and every expression of every selected person onto every other.

Like the fit, each operator computes everything first and writes the keys in one step
(shape_keys.KeyWriter), so a failure leaves the objects as they were, and undo takes it back.
"""

import bpy
import numpy as np

from . import shape_keys
from .operators.errors import InputError, expected_errors
from .operators.expression import (
    CLONE_METHODS,
    DEFAULT_CLONE,
    Cloner,
    head_level,
    motion_vectors,
)
from .operators.template import DEFAULT_TEMPLATE, template_of
from .progress import WindowProgress

_ERRORS = expected_errors()
TEMPLATE = shape_keys.TEMPLATE_PROPERTY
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


def check_heads(template, *objects) -> None:
    """Each object is a head fitted to `template` (at any level); InputError naming the object
    as the artist sees it otherwise."""
    for obj in objects:
        n = len(obj.data.vertices)
        try:
            head_level(template, shape_keys.neutral_vertices(obj), obj.name)
        except InputError:
            counts = ", ".join(f"{c:,}" for c in template.vertex_counts(3))
            raise InputError(
                f"{obj.name!r} has {n:,} vertices, so it is not a head fitted to {template.name} "
                f"(those have {counts}, ...): fit it first, or select the fitted heads"
            ) from None


def check_own_expression(neutral_obj, expression_obj) -> None:
    """The active head is a person's neutral and the selected one an expression of that person;
    InputError saying what to select otherwise."""
    person, shows = shape_keys.person_name(neutral_obj), shape_keys.expression_of(neutral_obj)
    theirs, other = shape_keys.person_name(expression_obj), shape_keys.expression_of(expression_obj)
    if shows != shape_keys.NEUTRAL and other == shape_keys.NEUTRAL:
        active, selected = shape_keys.describe(neutral_obj), shape_keys.describe(expression_obj)
        raise InputError(
            f"{active} is active and {selected} is selected: make the neutral the active object "
            "and select the expression"
        )
    if other == shape_keys.NEUTRAL:
        raise InputError(
            f"{shape_keys.describe(expression_obj)} is a neutral, not an expression: select the "
            f"fitted expression of {person}"
        )
    if shows != shape_keys.NEUTRAL:
        raise InputError(
            f"{shape_keys.describe(neutral_obj)} is not a neutral: make {person}'s fitted neutral "
            "the active object"
        )
    if person != theirs:
        raise InputError(
            f"{shape_keys.describe(expression_obj)} is not {person}'s: an expression goes on its "
            f"own person's neutral; to put {theirs}'s {other.replace('_', ' ')} on {person}, "
            "use Clone Expression"
        )


def clone_key_name(expression: str, person: str, method: str) -> str:
    """The clone's key: one per expression, source person and method, so that methods can be
    compared side by side (the default method's key has no suffix)."""
    name = f"{expression} from {person}"
    return name if method == DEFAULT_CLONE else f"{name} ({method})"


#: A clone key's slider reaches past 1, to exaggerate.
CLONE_SLIDER_MAX = 2.0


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


class MIMIC_OT_add_expression_key(bpy.types.Operator):
    """Add the selected fitted expression of this person to the active fitted neutral as a shape
    key: its motion, stabilised on the still parts of the head"""

    bl_idname = "mimic.add_expression_key"
    bl_label = "Add Expression as Shape Key"
    bl_description = (
        "Add the selected fitted expression to the active fitted neutral of the same person as a "
        "shape key"
    )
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
        if len(heads) != 2 or heads[0] != context.active_object:
            cls.poll_message_set(
                "Make the person's fitted neutral active and select their fitted expression"
            )
            return False
        return True

    def execute(self, context):
        neutral_obj, expression_obj = shape_keys.head_objects(context)
        try:
            template = shared_template(context, [neutral_obj, expression_obj])
            check_heads(template, neutral_obj, expression_obj)
            check_own_expression(neutral_obj, expression_obj)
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

    intensity: intensity_property()
    bl_idname = "mimic.clone_expression"
    bl_label = "Clone Expression"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        heads = shape_keys.head_objects(context)
        if len(heads) != 2 or heads[0] != context.active_object:
            cls.poll_message_set(
                "Make the other person's neutral active and select the head with the expression"
            )
            return False
        if shape_keys.active_key_name(heads[1]) is None:
            cls.poll_message_set(f"Make one of {heads[1].name}'s expression keys its active key")
            return False
        return True

    def execute(self, context):
        target, source = shape_keys.head_objects(context)
        expression = shape_keys.active_key_name(source)
        try:
            template = shared_template(context, [target, source])
            check_heads(template, target, source)
            person = shape_keys.person_name(source)
            if person == shape_keys.person_name(target):
                raise InputError(
                    f"{shape_keys.describe(source)} and {shape_keys.describe(target)} are both "
                    f"{person}'s: clone onto another person's neutral (use Add as Shape Key for "
                    "a person's own expression)"
                )
            source_expression, source_neutral = shape_keys.key_vertices(source, expression)
            cloner = Cloner(shape_keys.neutral_vertices(target), template)
            with WindowProgress(context, 1):
                # The key holds the whole motion; the intensity is its value.
                out = cloner.clone(source_neutral, source_expression, method=self.method)
            name = clone_key_name(expression, person, self.method)
            replaced = (
                target.data.shape_keys is not None and name in target.data.shape_keys.key_blocks
            )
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
                value=self.intensity,
                slider_max=CLONE_SLIDER_MAX,
            )
            writer.commit()
        except _ERRORS as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        target.active_shape_key_index = target.data.shape_keys.key_blocks.find(name)
        moved = np.linalg.norm(out - cloner.target_neutral, axis=1)
        self.report(
            {"INFO"},
            f"{'Replaced' if replaced else 'Added'} {name!r} on {target.name} ({self.method}, at "
            f"{self.intensity:g}): motion median {np.median(moved):.2f}, max {moved.max():.2f}",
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
        if len(shape_keys.head_objects(context)) < 2:
            cls.poll_message_set("Select the neutrals of two people or more")
            return False
        return True

    def execute(self, context):
        heads = shape_keys.head_objects(context)
        try:
            template = shared_template(context, heads)
            check_heads(template, *heads)
            people = {}
            for h in heads:
                person = shape_keys.person_name(h)
                if person in people:
                    raise InputError(
                        f"{shape_keys.describe(people[person])} and {shape_keys.describe(h)} are "
                        f"both {person}'s: select each person's neutral once"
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
                    out = cloners[t].clone_motion(sn, mv, method=self.method)
                    writer.add(
                        people[t],
                        clone_key_name(e, p, self.method),
                        out,
                        {
                            "kind": "clone",
                            "person": p,
                            "expression": e,
                            "from": people[p].name,
                            "method": self.method,
                        },
                        slider_max=CLONE_SLIDER_MAX,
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


class MIMIC_OT_add_arkit_keys(bpy.types.Operator):
    """Give the active fitted head the template's expressions as shape keys under ARKit's names
    (51 of the 52: no tongue), carried onto this person's face by deformation transfer"""

    bl_idname = "mimic.add_arkit_keys"
    bl_label = "Add ARKit Keys"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        if obj is None or obj.type != "MESH" or not obj.get(shape_keys.TEMPLATE_PROPERTY):
            cls.poll_message_set("Select a fitted head (imported or fitted in Blender)")
            return False
        return True

    def execute(self, context):
        from .operators.arkit import ARKIT_NAMES, arkit_shapes

        head = context.active_object
        try:
            template = shared_template(context, [head])
            check_heads(template, head)
            with WindowProgress(context, 1):
                shapes = arkit_shapes(shape_keys.neutral_vertices(head), template)
            writer = shape_keys.KeyWriter()
            for name in ARKIT_NAMES:
                if name in shapes:
                    record = {"kind": "arkit", "person": shape_keys.person_name(head)}
                    writer.add(head, name, shapes[name], record)
            writer.commit()
        except _ERRORS as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        missing = [n for n in ARKIT_NAMES if n not in shapes]
        self.report(
            {"INFO"},
            f"Added {len(shapes)} ARKit keys to {head.name}"
            + (f" ({', '.join(missing)} has no shape in {template.name})" if missing else ""),
        )
        return {"FINISHED"}


class MIMIC_OT_transfer_to_character(bpy.types.Operator):
    """Carry the shape keys of the selected fitted head onto the active character mesh, whatever
    its topology: each vertex of the character follows the point of the fit nearest to it"""

    bl_idname = "mimic.transfer_to_character"
    bl_label = "Transfer to Character"
    bl_options = {"REGISTER", "UNDO"}

    only_active: bpy.props.BoolProperty(
        name="Only the active key",
        default=False,
        description="Transfer the fitted head's active shape key only (else all of its keys)",
    )
    reach: bpy.props.FloatProperty(
        name="Reach",
        default=2.0,
        min=0.1,
        max=50.0,
        description="How far from the fitted head a character vertex may lie, in mm, and still "
        "follow it fully; the following fades out by twice this distance",
    )

    @classmethod
    def poll(cls, context):
        character = context.active_object
        heads = [o for o in shape_keys.head_objects(context)[1:] if o.get(TEMPLATE)]
        if character is None or character.type != "MESH" or character.get(TEMPLATE):
            cls.poll_message_set(
                "Make the character mesh active and select the template fitted to it"
            )
            return False
        if len(heads) != 1:
            cls.poll_message_set("Select one fitted head: the template fitted to this character")
            return False
        return True

    def execute(self, context):
        from .operators.character import CharacterBinding

        character = context.active_object
        (head,) = [o for o in shape_keys.head_objects(context)[1:] if o.get(TEMPLATE)]
        try:
            keys = _keys_to_transfer(head, self.only_active)
            mm = shape_keys.mm_per_unit(head) or 1.0
            basis = shape_keys.neutral_vertices(head)
            target = shape_keys.neutral_vertices(character)
            to_character = np.array(character.matrix_world.inverted() @ head.matrix_world)
            head_rest = (basis @ to_character[:3, :3].T + to_character[:3, 3]) * mm
            with WindowProgress(context, len(keys) + 1) as progress:
                binding = CharacterBinding(
                    head_rest, _triangles(head), target * mm, reach_mm=self.reach
                )
                progress.step()
                writer = shape_keys.KeyWriter()
                for name in keys:
                    shape, relative = shape_keys.key_vertices(head, name)
                    offsets = (shape - relative) @ to_character[:3, :3].T
                    moved = target + binding.offsets(offsets)
                    block = head.data.shape_keys.key_blocks[name]
                    writer.add(
                        character,
                        name,
                        moved,
                        {"kind": "character", "from": head.name, "key": name},
                        slider_max=block.slider_max,
                    )
                    progress.step()
                writer.commit()
        except _ERRORS as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report(
            {"INFO"},
            f"Transferred {len(keys)} shape key{'s' if len(keys) != 1 else ''} from {head.name} "
            f"to {character.name}: {int(binding.moving.sum()):,} of its {len(target):,} vertices "
            "follow the fit",
        )
        return {"FINISHED"}


def _triangles(obj) -> np.ndarray:
    from .blender_mesh import mesh_arrays

    return mesh_arrays(obj)[1]


def _keys_to_transfer(head, only_active: bool) -> list:
    """The head's shape keys to carry over (never its basis); InputError when there are none."""
    key = head.data.shape_keys
    blocks = [] if key is None else [b for b in key.key_blocks if b != key.reference_key]
    if only_active:
        active = shape_keys.active_key_name(head)
        blocks = [b for b in blocks if b.name == active]
    if not blocks:
        raise InputError(
            f"{head.name} has no {'active ' if only_active else ''}shape key to transfer: clone "
            "an expression onto it first (Clone Expression, with it active)"
        )
    return [b.name for b in blocks]
