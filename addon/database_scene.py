"""A database batch's results (``./mimic batch ... --out OUT``) as a Blender scene.

Every person is a collection holding their fitted neutral, laid out side by side. On each neutral:
- the person's own expressions as shape keys (the stabilised motion of OUT/motion), named by
  the expression (``big_smile``);
- every other person's expressions cloned onto it (OUT/clones), named ``big_smile from S2``;
- the analysis of each own expression as colour attributes,
  ``mimic_<map>_<plane>_<expression>`` (OUT/analysis/PERSON/EXPRESSION/maps.npz), with the
  face's quadrants on the front plane shown.

Everything is read before anything is made; the scene is then built and saved in one step, to a
temporary name renamed into place.
"""

import json
import os
import uuid
from pathlib import Path

import bpy
import numpy as np

from . import blender_mesh, shape_keys
from .analysis_ops import MAP_ITEMS
from .analysis_ops import attribute_name as analysis_attribute
from .operators.analysis import PLANES
from .operators.batch import FINISHED, RECORD_NAME
from .operators.database import NEUTRAL
from .operators.errors import InputError
from .operators.mesh_io import read_mesh
from .operators.outputs import TEMP_PREFIX
from .operators.template import head_corner_uv

COLLECTION = "Mimic database"
MAP_KINDS = tuple(kind for kind, _, _ in MAP_ITEMS)
#: The gap between two people's heads, as a share of a head's width.
SPACING = 1.4


def attribute_name(kind: str, plane: str, expression: str) -> str:
    """The analysis panel's attribute of this map, for one of the person's expressions."""
    return f"{analysis_attribute(kind, plane)}_{expression}"


def read_results(out: Path) -> dict:
    """person -> {"neutral": Mesh, "keys": {name: (vertices, record)}, "maps": {expr: npz}}."""
    out = Path(out)
    try:
        doc = json.loads((out / RECORD_NAME).read_text())
    except (OSError, ValueError) as e:
        raise InputError(f"{out}: no batch results to show ({RECORD_NAME}: {e})") from None
    items = {r["id"]: r for r in doc["items"] if r["status"] in FINISHED}
    people: dict[str, dict] = {}
    for r in items.values():
        if r["kind"] == "fit" and r["expression"] == NEUTRAL:
            people[r["person"]] = {
                "neutral": read_mesh(out / r["files"]["head"]),
                "keys": {},
                "maps": {},
            }
    for r in sorted(items.values(), key=lambda r: r["id"]):
        person, expression = r["person"], r["expression"]
        if r["kind"] == "motion" and person in people:
            with np.load(out / r["files"]["motion"]) as f:
                motion = np.array(f["motion_vectors"])
            neutral = people[person]["neutral"].vertices
            people[person]["keys"][expression] = (
                neutral + motion,
                {"kind": "expression", "person": person, "from": f"{person} {expression}"},
            )
        elif r["kind"] == "clone" and r["target"] in people:
            head = read_mesh(out / r["files"]["head"])
            people[r["target"]]["keys"][f"{expression} from {person}"] = (
                head.vertices,
                {"kind": "clone", "person": person, "from": f"{person} {expression}"},
            )
        elif r["kind"] == "analysis" and person in people:
            with np.load(out / r["files"]["maps"]) as f:
                people[person]["maps"][expression] = {
                    k: np.array(f[k]) for k in f.files if k.startswith("colour_")
                }
    if not people:
        raise InputError(f"{out}: the batch fitted no neutral, so there is nothing to show")
    return people


def add_to_scene(context, people: dict) -> list:
    """Makes the people's objects in a "Mimic database" collection of the scene; returns them."""
    root = bpy.data.collections.new(COLLECTION)
    context.scene.collection.children.link(root)
    made, x = [], 0.0
    try:
        for person, data in sorted(people.items()):
            mesh = data["neutral"]
            v = blender_mesh.y_up_to_z_up(mesh.vertices)
            width = float(np.ptp(v[:, 0])) or 1.0
            collection = bpy.data.collections.new(person)
            root.children.link(collection)
            obj = blender_mesh.new_mesh_object(
                f"{person}_neutral",
                v,
                mesh.faces,
                collection,
                corner_uv=head_corner_uv(mesh.meta.get("template"), mesh.faces),
            )
            made.append(obj)
            obj.location.x = x - float(v[:, 0].mean())
            x += SPACING * width
            obj[shape_keys.TEMPLATE_PROPERTY] = mesh.meta.get("template", "")
            obj[shape_keys.PERSON_PROPERTY] = person
            obj["mimic_expression"] = NEUTRAL
            if mesh.meta.get("mm_per_unit"):
                obj["mimic_mm_per_unit"] = float(mesh.meta["mm_per_unit"])
            writer = shape_keys.KeyWriter()
            # The person's own expressions first, then what the others lent them.
            keys = sorted(
                data["keys"].items(), key=lambda k: (k[1][1]["kind"] != "expression", k[0])
            )
            for name, (vertices, record) in keys:
                writer.add(obj, name, blender_mesh.y_up_to_z_up(vertices), record)
            writer.commit()
            for expression, colours in data["maps"].items():
                for kind in MAP_KINDS:
                    for plane in PLANES:
                        rgb = colours[f"colour_{kind}_{plane}"]
                        rgba = np.hstack([rgb, np.ones((len(rgb), 1))])
                        blender_mesh.set_point_colours(
                            obj.data, attribute_name(kind, plane, expression), rgba
                        )
            shown = next(iter(sorted(data["maps"])), None)
            if shown is not None:
                attrs = obj.data.color_attributes
                attrs.active_color = attrs[attribute_name("quadrants", "xy", shown)]
    except Exception:
        for obj in made:
            blender_mesh.remove_object(obj)
        for c in list(root.children):
            bpy.data.collections.remove(c)
        bpy.data.collections.remove(root)
        raise
    return made


def build_scene(out, blend) -> list:
    """A new scene of the batch's results in `out`, saved to `blend` (for ``--blend``)."""
    people = read_results(Path(out))
    bpy.ops.wm.read_homefile(use_empty=True)
    made = add_to_scene(bpy.context, people)
    for area_type in ("VIEW_3D",):  # attribute colours in solid mode, where a window exists
        for screen in bpy.data.screens:
            for area in screen.areas:
                if area.type == area_type:
                    area.spaces[0].shading.color_type = "VERTEX"
    save_atomic(Path(blend))
    return made


def save_atomic(path: Path) -> None:
    """Saves the open file as `path`, through a temporary name in its folder. The temporary file
    must not exist beforehand, or Blender keeps a backup of it (.blend1)."""
    path = path.resolve()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f"{TEMP_PREFIX}{uuid.uuid4().hex}.blend"
    try:
        bpy.ops.wm.save_as_mainfile(filepath=str(tmp), copy=True, compress=True)
        os.replace(tmp, path)
    finally:
        for leftover in (tmp, tmp.with_suffix(".blend1")):
            if leftover.exists():
                leftover.unlink()
