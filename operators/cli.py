"""The command line: ``./mimic <command> ...`` under python3, or inside Blender as
``blender -b --python mimic -- <command> ...``.

Exit status: 0 on success, 2 when the input is wrong (the message says what), 1 on any other
failure.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from . import validate
from ._native import core
from .fit import DEFAULT_METHOD, METHODS, STAGES, FitOptions, fit
from .landmarks import read_landmarks
from .expression import CLONE_METHODS, DEFAULT_CLONE, clone, motion_vectors
from .mesh_io import Mesh, read_mesh, write_mesh
from .progress import TerminalBar
from .registration import register
from .report import fit_report, write_report
from .sparse import KERNELS
from .template import available_templates, load_template, template_of


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mimic", description="Fit scanned faces to one topology.")
    p.add_argument("--version", action="version", version=f"mimic {core.__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    f = sub.add_parser("fit", help="fit the template to a scan",
                       description="Fit the generic head to a scan: registration, RBF warp, "
                                   "Loop subdivision.")
    f.add_argument("scan", type=Path, help="the scan, .ply or .obj (optionally .gz/.xz)")
    f.add_argument("--landmarks", "-l", type=Path, required=True, help="landmark JSON of the scan")
    f.add_argument("--out", "-o", type=Path, required=True, help="fitted head, .ply or .obj")
    f.add_argument("--report", "-r", type=Path, help="write a JSON report here")
    f.add_argument("--subdivisions", "-s", type=int, default=0, choices=range(4), metavar="N",
                   help="Loop subdivision level 0-3 (default 0: the template's own vertices)")
    f.add_argument("--frame", choices=("scan", "template"), default="scan",
                   help="write the result over the scan (default) or in template space (mm)")
    f.add_argument("--method", choices=sorted(METHODS), default=None,
                   help=f"fitting method (default {DEFAULT_METHOD}, or nicp for a template "
                        "without a morphable model)")
    f.add_argument("--template", "-t", default="ict_skin",
                   help=f"template name ({', '.join(available_templates())}) or template.json path")
    f.add_argument("--landmarks-used", metavar="NAMES|SET",
                   help="the landmarks that drive the fit: comma-separated names, a landmark set "
                        "of the template (ibug68, registration13, full128), or 'template' for "
                        "every file landmark the template defines (default: all in the file)")
    f.add_argument("--registration-landmarks", metavar="NAMES|SET",
                   help="comma-separated landmark names, or a landmark set of the template, to "
                        "register with (default: the landmarks used)")
    f.add_argument("--kernel", choices=KERNELS, help="override the method's RBF kernel")
    f.add_argument("--length-scale", type=float, help="RBF length scale, mm")
    f.add_argument("--regularization", type=float, help="RBF smoothing (0 interpolates)")
    f.add_argument("--until", choices=STAGES, default=STAGES[-1], help="stop after this stage")
    f.add_argument("--neutral", type=Path, metavar="NEUTRAL_FIT",
                   help="the person's fitted neutral (any frame): fit this expression scan from "
                        "it, so that what does not move keeps its place")
    f.add_argument("--quiet", "-q", action="store_true", help="no progress bar")

    r = sub.add_parser("register", help="move a scan into template space by its landmarks")
    r.add_argument("scan", type=Path)
    r.add_argument("--landmarks", "-l", type=Path, required=True)
    r.add_argument("--out", "-o", type=Path, required=True, help="the registered scan (mm)")
    r.add_argument("--template", "-t", default="ict_skin")
    r.add_argument("--plain", action="store_true", help="plain least squares, not robust")
    r.add_argument("--report", type=Path, help="write the transform as JSON here")

    x = sub.add_parser("expression", help="motion vectors of a fitted expression",
                       description="Motion vectors (expression - neutral) of two fitted heads of "
                                   "one person, stabilised on the still parts of the head, in the "
                                   "neutral's frame.")
    x.add_argument("--neutral", type=Path, required=True, help="the fitted neutral head")
    x.add_argument("--expression", type=Path, required=True, help="the fitted expression head")
    x.add_argument("--out", "-o", type=Path, required=True, help="MV.npz")
    x.add_argument("--template", "-t", default=None, help="template (default: recorded in the files)")
    x.add_argument("--no-stabilise", action="store_true", help="plain subtraction, no alignment")
    x.add_argument("--whole-head", action="store_true",
                   help="keep motion everywhere (by default it fades out beyond the face)")

    c = sub.add_parser("clone", help="put one person's expression on another's neutral",
                       description="Clone an expression onto another person's fitted neutral; the "
                                   "result is in the target neutral's frame.")
    c.add_argument("--source-neutral", type=Path, required=True)
    c.add_argument("--source-expression", type=Path, required=True)
    c.add_argument("--target-neutral", type=Path, required=True)
    c.add_argument("--out", "-o", type=Path, required=True)
    c.add_argument("--method", choices=CLONE_METHODS, default=DEFAULT_CLONE,
                   help=f"cloning method (default {DEFAULT_CLONE})")
    c.add_argument("--intensity", type=float, default=1.0,
                   help="0.5 is about a small smile made from a big one; above 1 exaggerates")
    c.add_argument("--template", "-t", default=None, help="template (default: recorded in the files)")

    s = sub.add_parser("subdivide", help="Loop-subdivide a triangle mesh")
    s.add_argument("mesh", type=Path)
    s.add_argument("--level", type=int, required=True, choices=range(4), metavar="N")
    s.add_argument("--out", "-o", type=Path, required=True)

    sub.add_parser("templates", help="list the shipped templates")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return {"fit": _fit, "register": _register, "subdivide": _subdivide,
                "templates": _templates, "expression": _expression,
                "clone": _clone}[args.command](args)
    except (ValueError, FileNotFoundError) as e:
        print(f"mimic {args.command}: error: {e}", file=sys.stderr)
        return 2


def _landmark_names(spec: str | None, template, file_names=None) -> list[str] | None:
    """Names from a --landmarks-used / --registration-landmarks value."""
    if not spec:
        return None
    if spec == "template" and file_names is not None:
        return [n for n in file_names if n in template.landmark_names]
    if spec in template.landmark_sets:
        return list(template.landmark_sets[spec])
    return [n.strip() for n in spec.split(",") if n.strip()]


def _fit(args) -> int:
    t0 = time.perf_counter()
    template = load_template(args.template)
    scan = read_mesh(args.scan)
    lm = read_landmarks(args.landmarks)
    neutral = None
    if args.neutral:
        neutral_mesh = read_mesh(args.neutral)
        _same_template([neutral_mesh], [args.neutral], template)
        neutral = neutral_mesh.vertices
    t_read = (time.perf_counter() - t0) * 1e3
    options = FitOptions(method=args.method, subdivisions=args.subdivisions, neutral=neutral,
                         landmarks_used=_landmark_names(args.landmarks_used, template, lm.names),
                         registration_landmarks=_landmark_names(args.registration_landmarks, template),
                         kernel=args.kernel, length_scale=args.length_scale,
                         regularization=args.regularization, until=args.until)
    bar = None if args.quiet else TerminalBar(f"fit {args.scan.name} ")
    result = fit(scan, lm, template, options, progress=bar)
    t1 = time.perf_counter()
    write_mesh(args.out, result.mesh(args.frame))
    t_write = (time.perf_counter() - t1) * 1e3
    if args.report:
        doc = fit_report(result, frame=args.frame, scan=scan, scan_path=args.scan,
                         landmarks_path=args.landmarks, output_path=args.out,
                         timings_ms={"read": t_read, "write": t_write})
        write_report(args.report, doc)
    reg = result.registration
    outliers = result.landmark_check.inconsistent if result.landmark_check else []
    print(f"{args.out}: {len(result.vertices)} vertices ({args.frame} frame); scale "
          f"{reg.scale:.4g} mm per scan unit ({reg.detected_units})"
          + (f"; outlying landmarks: {', '.join(outliers)}" if outliers else ""))
    for w in reg.warnings:
        print(f"warning: {w}", file=sys.stderr)
    return 0


def _same_template(meshes, paths, template=None):
    """The template the fitted heads in these files were made with (see template_of)."""
    return template_of({str(p): m.meta.get("template") for m, p in zip(meshes, paths)}, template)


def _expression(args) -> int:
    neutral, expression = read_mesh(args.neutral), read_mesh(args.expression)
    template = _same_template([neutral, expression], [args.neutral, args.expression],
                              load_template(args.template) if args.template else None)
    mv = motion_vectors(neutral.vertices, expression.vertices, template,
                        stabilise=not args.no_stabilise, confine=not args.whole_head)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    t = mv.stabilisation
    np.savez_compressed(args.out, motion_vectors=mv.vectors, unstabilised=mv.unstabilised,
                        stabilisation=np.asarray(t.matrix()), template=template.name,
                        level=mv.level)
    d = mv.as_dict()
    print(f"{args.out}: {d['vertices']} motion vectors in the neutral's frame; length median "
          f"{d['length_median']:.2f}, p95 {d['length_p95']:.2f}; stabilisation turned the head "
          f"{d['stabilisation']['rotation_deg']:.2f} degrees (plain subtraction differs by "
          f"{d['unstabilised_difference_median']:.2f} median)")
    return 0


def _clone(args) -> int:
    paths = [args.source_neutral, args.source_expression, args.target_neutral]
    meshes = [read_mesh(p) for p in paths]
    template = _same_template(meshes, paths,
                              load_template(args.template) if args.template else None)
    sn, se, tn = meshes
    out = clone(sn.vertices, se.vertices, tn.vertices, template, method=args.method,
                intensity=validate.scalar("intensity", args.intensity))
    write_mesh(args.out, Mesh(out, tn.faces, dict(tn.meta)))
    moved = np.linalg.norm(out - tn.vertices, axis=1)
    print(f"{args.out}: {len(out)} vertices in the target's frame ({args.method}, intensity "
          f"{args.intensity:g}); displacement median {np.median(moved):.2f}, max {moved.max():.2f}")
    return 0


def _register(args) -> int:
    template = load_template(args.template)
    scan = read_mesh(args.scan)
    reg = register(read_landmarks(args.landmarks), template, robust=not args.plain)
    write_mesh(args.out, Mesh(reg.to_template(scan.vertices), scan.faces))
    if args.report:
        write_report(args.report, reg.as_dict())
    print(f"{args.out}: scale {reg.scale:.4g} mm per scan unit ({reg.detected_units}), "
          f"rms {np.sqrt(np.mean(reg.residuals ** 2)):.2f} mm")
    return 0


def _subdivide(args) -> int:
    mesh = read_mesh(args.mesh)
    loop = core.LoopSubdivision(mesh.num_vertices, mesh.faces, validate.integer("level", args.level, low=0, high=3))
    write_mesh(args.out, Mesh(loop.refine(mesh.vertices), loop.refined_faces))
    print(f"{args.out}: {loop.num_refined_vertices} vertices")
    return 0


def _templates(args) -> int:
    for name in available_templates():
        t = load_template(name)
        print(f"{name}: {t.num_vertices} vertices, {len(t.landmark_names)} landmarks, regions "
              f"{', '.join(sorted(t.regions))}")
    return 0
