#!/usr/bin/python3
"""Writes docs/landmarks.md, the table of a template's landmarks, from its template.json.

tools/doc_landmarks.py [data/templates/ict_skin/template.json] > docs/landmarks.md
"""

import json
import sys
from pathlib import Path

path = Path(
    sys.argv[1]
    if len(sys.argv) > 1
    else Path(__file__).resolve().parents[1] / "data/templates/ict_skin/template.json"
)
doc = json.loads(path.read_text())
sets = doc.get("landmark_sets", {})
print(f"# Landmarks of the `{doc['name']}` template\n")
print(
    f"{len(doc['landmarks'])} landmarks. Sets: "
    + "; ".join(f"`{k}` ({len(v)})" for k, v in sets.items())
    + ".\n"
)
print(
    "Each sits on a template vertex (ICT order; `vertex`) or at barycentric coordinates on a "
    'triangle. "Right" is the subject\'s right (x < 0). A landmark file may carry any of them; '
    "the fit uses those it is given (see `--landmarks-used`). The rendered positions are in "
    "`template_landmarks.png`.\n"
)
print("| name | anatomy | vertex | in sets |")
print("|---|---|---|---|")
for lm in doc["landmarks"]:
    where = lm.get("vertex", f"triangle {lm.get('triangle')} {lm.get('barycentric')}")
    member = ", ".join(k for k, v in sets.items() if lm["name"] in v and k != "full128")
    print(f"| `{lm['name']}` | {lm.get('anatomy', '')} | {where} | {member} |")
print("\n## Regions\n")
print("| region | vertices | what |")
print("|---|---|---|")
for name, spec in doc.get("regions", {}).items():
    count = sum(b - a for a, b in spec.get("ranges", [])) + len(spec.get("vertices", []))
    print(f"| `{name}` | {count} | {spec.get('description', '')} |")
