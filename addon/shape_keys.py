"""Shape keys of fitted heads: reading a head's neutral and its expressions as arrays, and writing
new keys in one step that can be taken back whole.

Mimic records on each head object, under ``mimic_shape_keys``, which keys it made and from
what: ``{"<key>": {"kind": "expression" | "clone", "person": ..., "from": ...}}``. A key of kind
"expression" is the person's own (stabilised motion from a fitted expression); "clone" keys came
from another person and are never passed on again.
"""

import json

import numpy as np

from .blender_mesh import coordinates

KEYS_PROPERTY = "mimic_shape_keys"
PERSON_PROPERTY = "mimic_person"
TEMPLATE_PROPERTY = "mimic_template"
_SUFFIXES = (" fitted", "_fitted", ".fitted")
_NEUTRAL_SUFFIXES = ("_neutral", " neutral", "-neutral")


def _strip(name: str, suffixes) -> str:
    for s in suffixes:
        if name.endswith(s) and len(name) > len(s):
            return name[: -len(s)]
    return name


def person_name(obj) -> str:
    """The person a head belongs to: its ``mimic_person`` property, else its name without
    " fitted" and "_neutral" ("S1_neutral fitted" is S1)."""
    return obj.get(PERSON_PROPERTY) or _strip(_strip(obj.name, _SUFFIXES), _NEUTRAL_SUFFIXES)


def expression_name(expression_obj, person: str) -> str:
    """A key name for a fitted expression object: its name without " fitted" and without the
    person's prefix ("S1_big_smile fitted" of S1 is big_smile)."""
    name = _strip(expression_obj.name, _SUFFIXES)
    for sep in ("_", " ", "-"):
        if name.startswith(person + sep) and len(name) > len(person) + 1:
            return name[len(person) + 1 :]
    return name


def records(obj) -> dict:
    try:
        return json.loads(obj.get(KEYS_PROPERTY, "{}"))
    except (TypeError, ValueError):
        return {}


def own_expressions(obj) -> list:
    """The names of the person's own expression keys on `obj` that still exist."""
    keys = obj.data.shape_keys.key_blocks if obj.data.shape_keys else {}
    return [k for k, r in records(obj).items() if r.get("kind") == "expression" and k in keys]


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

    def add(self, obj, name: str, vertices: np.ndarray, record: dict) -> None:
        if len(vertices) != len(obj.data.vertices):
            raise ValueError(
                f"the key {name!r} has {len(vertices)} vertices but {obj.name!r} has "
                f"{len(obj.data.vertices)}"
            )
        if not np.all(np.isfinite(vertices)):
            raise ValueError(f"the key {name!r} for {obj.name!r} is not finite")
        self.pending.append((obj, name, np.ascontiguousarray(vertices, np.float32).ravel(), record))

    def commit(self) -> list:
        added_basis, added, overwritten, old_records = [], [], [], {}
        try:
            for obj, name, co, record in self.pending:
                me = obj.data
                if obj.name not in old_records:
                    old_records[obj.name] = (obj, obj.get(KEYS_PROPERTY))
                if me.shape_keys is None:
                    obj.shape_key_add(name="Basis", from_mix=False)
                    added_basis.append(obj)
                blocks = me.shape_keys.key_blocks
                if name in blocks:
                    block = blocks[name]
                    overwritten.append((block, coordinates(block.data)))
                else:
                    block = obj.shape_key_add(name=name, from_mix=False)
                    block.value = 0.0
                    added.append((obj, block))
                block.relative_key = me.shape_keys.reference_key
                block.data.foreach_set("co", co)
                recs = records(obj)
                recs[name] = record
                obj[KEYS_PROPERTY] = json.dumps(recs)
                me.update()
        except Exception:
            for block, co in overwritten:
                block.data.foreach_set("co", np.ascontiguousarray(co, np.float32).ravel())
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
        return [(obj.name, name) for obj, name, _, _ in self.pending]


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
