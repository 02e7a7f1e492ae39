"""Shape keys of fitted heads: reading a head's neutral and its expressions as arrays, and writing
new keys in one step that can be taken back whole.

Mimic records on each head object, under ``mimic_shape_keys``, which keys it made and from
what: ``{"<key>": {"kind": "expression" | "clone", "person": ..., "from": ...}}``. A key of kind
"expression" is the person's own (stabilised motion from a fitted expression); "clone" keys came
from another person and are never passed on again.
"""

import json
import re

import numpy as np

from .blender_mesh import coordinates

KEYS_PROPERTY = "mimic_shape_keys"
PERSON_PROPERTY = "mimic_person"
EXPRESSION_PROPERTY = "mimic_expression"
NEUTRAL = "neutral"
#: Blender's ".001" on a name that was taken already.
_COPY = re.compile(r"\.\d{3}$")
TEMPLATE_PROPERTY = "mimic_template"
_SUFFIXES = (" fitted", "_fitted", ".fitted")


def _strip(name: str, suffixes) -> str:
    for s in suffixes:
        if name.endswith(s) and len(name) > len(s):
            return name[: -len(s)]
    return name


def _base(name: str) -> str:
    """A head's name without Blender's ".001" and without " fitted"."""
    return _strip(_COPY.sub("", _strip(_COPY.sub("", name), _SUFFIXES)), _SUFFIXES)


def person_name(obj) -> str:
    """The person a head belongs to: its recorded person (``mimic_person``, from its file, its
    fit or the panel), else its name up to the first underscore ("S1_neutral fitted" and
    "S1_big_smile.001" are S1's)."""
    recorded = obj.get(PERSON_PROPERTY)
    if recorded:
        return recorded
    return _base(obj.name).partition("_")[0] or obj.name


def expression_of(obj) -> str:
    """What a head shows: its recorded expression (``mimic_expression``), else its name after
    the person's ("S1_big_smile fitted" shows big_smile; "S1 fitted" its neutral)."""
    recorded = obj.get(EXPRESSION_PROPERTY)
    if recorded:
        return recorded
    _, _, expression = _base(obj.name).partition("_")
    return expression or NEUTRAL


def expression_name(expression_obj, person: str) -> str:
    """A key name for a fitted expression object: what it shows."""
    return expression_of(expression_obj)


def describe(obj) -> str:
    """A head as the artist sees it: its object's name, and whose and what it is."""
    return f"{obj.name!r} ({person_name(obj)}, {expression_of(obj).replace('_', ' ')})"


def records(obj) -> dict:
    try:
        return json.loads(obj.get(KEYS_PROPERTY, "{}"))
    except (TypeError, ValueError):
        return {}


def own_expressions(obj) -> list:
    """The names of the person's own expression keys on `obj` that still exist."""
    keys = obj.data.shape_keys.key_blocks if obj.data.shape_keys else {}
    return [k for k, r in records(obj).items() if r.get("kind") == "expression" and k in keys]


def mm_per_unit(obj) -> float | None:
    """Millimetres per unit of the head's mesh, from its fit or import record, or None."""
    try:
        info = json.loads(obj.get("mimic_fit", "{}"))
    except (TypeError, ValueError):
        info = {}
    if info.get("mm_per_unit"):
        return float(info["mm_per_unit"])
    if obj.get("mimic_mm_per_unit"):
        return float(obj["mimic_mm_per_unit"])
    return None


def fitted_scan(context, head):
    """The scan a head was fitted to, in this scene (its fit record names it), or None."""
    try:
        name = json.loads(head.get("mimic_fit", "{}")).get("scan")
    except (TypeError, ValueError):
        return None
    obj = context.scene.objects.get(name) if name else None
    return obj if obj is not None and obj.type == "MESH" else None


def neutral_vertices(obj) -> np.ndarray:
    """The head's neutral shape in its local frame: the basis key if it has keys, else the mesh."""
    key = obj.data.shape_keys
    if key is not None and key.reference_key is not None:
        return coordinates(key.reference_key.data)
    return coordinates(obj.data.vertices)


def key_vertices(obj, name: str):
    """(the key's vertices, the vertices of the key it is relative to), local frame."""
    key = obj.data.shape_keys
    if key is None or name not in key.key_blocks:
        raise ValueError(f"{obj.name!r} has no shape key {name!r}")
    block = key.key_blocks[name]
    if block == key.reference_key:
        raise ValueError(f"{name!r} is the basis of {obj.name!r}, not an expression")
    return coordinates(block.data), coordinates(block.relative_key.data)


def world_vertices_in(obj, other, vertices: np.ndarray) -> np.ndarray:
    """`vertices` of `other` (its local frame) in `obj`'s local frame, through the world."""
    m = np.array(obj.matrix_world.inverted() @ other.matrix_world)
    return vertices @ m[:3, :3].T + m[:3, 3]


class KeyWriter:
    """Collects shape keys to write, then writes them all or none.

    ``add`` only records; ``commit`` writes every key (a Basis first where a mesh has none) with
    a float32 ``foreach_set``, and on any error removes what it added and restores what it
    overwrote, so the objects are left as they were.
    """

    def __init__(self):
        self.pending = []

    def add(
        self, obj, name: str, vertices: np.ndarray, record: dict, value=None, slider_max=None
    ) -> None:
        if len(vertices) != len(obj.data.vertices):
            raise ValueError(
                f"the key {name!r} has {len(vertices)} vertices but {obj.name!r} has "
                f"{len(obj.data.vertices)}"
            )
        if not np.all(np.isfinite(vertices)):
            raise ValueError(f"the key {name!r} for {obj.name!r} is not finite")
        co = np.ascontiguousarray(vertices, np.float32).ravel()
        self.pending.append((obj, name, co, record, value, slider_max))

    def commit(self) -> list:
        added_basis, added, overwritten, old_records = [], [], [], {}
        try:
            for obj, name, co, record, value, slider_max in self.pending:
                me = obj.data
                if obj.name not in old_records:
                    old_records[obj.name] = (obj, obj.get(KEYS_PROPERTY))
                if me.shape_keys is None:
                    obj.shape_key_add(name="Basis", from_mix=False)
                    added_basis.append(obj)
                blocks = me.shape_keys.key_blocks
                if name in blocks:
                    block = blocks[name]
                    overwritten.append(
                        (block, coordinates(block.data), block.value, block.slider_max)
                    )
                else:
                    block = obj.shape_key_add(name=name, from_mix=False)
                    block.value = 0.0
                    added.append((obj, block))
                block.relative_key = me.shape_keys.reference_key
                block.data.foreach_set("co", co)
                if slider_max is not None:
                    block.slider_max = max(slider_max, block.slider_max)
                if value is not None:
                    block.value = value
                recs = records(obj)
                recs[name] = record
                obj[KEYS_PROPERTY] = json.dumps(recs)
                me.update()
        except Exception:
            for block, co, value, slider_max in overwritten:
                block.data.foreach_set("co", np.ascontiguousarray(co, np.float32).ravel())
                block.slider_max, block.value = slider_max, value
            for obj, block in reversed(added):
                obj.shape_key_remove(block)
            for obj in added_basis:
                obj.shape_key_clear()
            for obj, value in old_records.values():
                if value is None:
                    obj.pop(KEYS_PROPERTY, None)
                else:
                    obj[KEYS_PROPERTY] = value
            raise
        return [(p[0].name, p[1]) for p in self.pending]


def head_objects(context):
    """The selected mesh objects, the active one first."""
    selected = [o for o in context.selected_objects if o.type == "MESH"]
    active = context.active_object
    if active is not None and active in selected:
        selected.remove(active)
        selected.insert(0, active)
    return selected


def active_key_name(obj):
    key = obj.data.shape_keys if obj is not None and obj.type == "MESH" else None
    if key is None or obj.active_shape_key is None or obj.active_shape_key == key.reference_key:
        return None
    return obj.active_shape_key.name
