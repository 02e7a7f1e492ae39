"""The command line: ``./mimic <command> ...`` under python3, or inside Blender as
``blender -b --python mimic -- <command> ...``.

Exit status (errors.py has the table): 0 done; 2 the input was wrong (nothing written, the
message says what); 3 done but judged poor (written and flagged; 0 with --accept-poor); 4 an I/O
or resource failure (disk full, unwritable, out of memory; nothing half-written); 5 a batch
with failed items; 1 a bug, with its traceback.
"""

from __future__ import annotations

import argparse
import sys
import time
import traceback
from pathlib import Path

import numpy as np

from . import validate
from ._native import core
from .analysis import DEFAULT_MIN_MOTION_MM
from .database import person_and_expression
from .errors import EXIT_BUG, EXIT_OK, EXIT_POOR, InputError, classify
from .expression import CLONE_METHODS, DEFAULT_CLONE, clone, motion_file, motion_vectors
from .fit import DEFAULT_METHOD, METHODS, UNTIL, FitOptions, check_landmarks_on_scan, fit
from .landmarks import read_landmarks
from .mesh_io import Mesh, read_mesh, write_mesh
from .outputs import check_outputs, json_bytes, write_atomic
from .progress import TerminalBar
from .registration import register
from .report import fit_report, judged_fit, write_report
from .sparse import KERNELS
from .template import available_templates, load_template, template_of


def _subdivisions_argument(parser, of: str) -> None:
    parser.add_argument(
        "--subdivisions",
        "-s",
        type=int,
        default=0,
        choices=range(4),
        metavar="N",
        help=f"Loop subdivision level 0-3{of} (default 0: the template's own vertices)",
    )


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mimic", description="Fit scanned faces to one topology.")
    p.add_argument("--version", action="version", version=f"mimic {core.__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    f = sub.add_parser(
        "fit",
        help="fit the template to a scan",
        description="Fit the generic head to a scan: registration, a check of the landmarks, the "
        "morphable model or an RBF warp, non-rigid ICP, Loop subdivision, a snap onto the scan "
        "and fold repair (--method thesis: the thesis's cylindrical projection instead).",
    )
    f.add_argument("scan", type=Path, help="the scan, .ply or .obj (optionally .gz/.xz)")
    f.add_argument("--landmarks", "-l", type=Path, required=True, help="landmark JSON of the scan")
    f.add_argument("--out", "-o", type=Path, required=True, help="fitted head, .ply or .obj")
    f.add_argument("--report", "-r", type=Path, help="write a JSON report here")
    _subdivisions_argument(f, "")
    f.add_argument(
        "--frame",
        choices=("scan", "template"),
        default="scan",
        help="write the result over the scan (default) or in template space (mm)",
    )
    f.add_argument(
        "--method",
        choices=sorted(METHODS),
        default=None,
        help=f"fitting method (default {DEFAULT_METHOD}, or nicp for a template "
        "without a morphable model)",
    )
    f.add_argument(
        "--template",
        "-t",
        default="ict_skin",
        help=f"template name ({', '.join(available_templates())}) or template.json path",
    )
    f.add_argument(
        "--landmarks-used",
        metavar="NAMES|SET",
        help="the landmarks that drive the fit: comma-separated names, a landmark set "
        "of the template (ibug68, registration13, full128), or 'template' for "
        "every file landmark the template defines (default: all in the file)",
    )
    f.add_argument(
        "--registration-landmarks",
        metavar="NAMES|SET",
        help="comma-separated landmark names, or a landmark set of the template, to "
        "register with (default: the landmarks used)",
    )
    f.add_argument("--kernel", choices=KERNELS, help="override the method's RBF kernel")
    f.add_argument("--length-scale", type=float, help="RBF length scale, mm")
    f.add_argument("--regularization", type=float, help="RBF smoothing (0 interpolates)")
    f.add_argument("--until", choices=UNTIL, default=UNTIL[-1], help="stop after this stage")
    f.add_argument(
        "--neutral",
        type=Path,
        metavar="NEUTRAL_FIT",
        help="the person's fitted neutral (any frame): fit this expression scan from "
        "it, so that what does not move keeps its place",
    )
    f.add_argument(
        "--neutral-scan",
        type=Path,
        metavar="NEUTRAL_SCAN",
        help="the scan the --neutral was fitted to, in its frame: where it and this scan "
        "have colour, the skin is followed by it",
    )
    f.add_argument(
        "--person", help="who the scan shows (default: the file name up to its first underscore)"
    )
    f.add_argument(
        "--expression",
        help="what the scan shows, e.g. neutral (default: the file "
        "name after its first underscore)",
    )
    f.add_argument(
        "--accept-poor",
        action="store_true",
        help="exit 0 even when the fit's own figures judge it poor (exit 3)",
    )
    f.add_argument("--quiet", "-q", action="store_true", help="no progress bar")

    r = sub.add_parser("register", help="move a scan into template space by its landmarks")
    r.add_argument("scan", type=Path)
    r.add_argument("--landmarks", "-l", type=Path, required=True)
    r.add_argument("--out", "-o", type=Path, required=True, help="the registered scan (mm)")
    r.add_argument("--template", "-t", default="ict_skin")
    r.add_argument("--plain", action="store_true", help="plain least squares, not robust")
    r.add_argument("--report", type=Path, help="write the transform as JSON here")

    x = sub.add_parser(
        "expression",
        help="motion vectors of a fitted expression",
        description="Motion vectors (expression - neutral) of two fitted heads of "
        "one person, stabilised on the still parts of the head, in the "
        "neutral's frame.",
    )
    x.add_argument("--neutral", type=Path, required=True, help="the fitted neutral head")
    x.add_argument("--expression", type=Path, required=True, help="the fitted expression head")
    x.add_argument("--out", "-o", type=Path, required=True, help="MV.npz")
    x.add_argument(
        "--template", "-t", default=None, help="template (default: recorded in the files)"
    )
    x.add_argument("--no-stabilise", action="store_true", help="plain subtraction, no alignment")
    x.add_argument(
        "--whole-head",
        action="store_true",
        help="keep motion everywhere (by default it fades out beyond the face)",
    )

    c = sub.add_parser(
        "clone",
        help="put one person's expression on another's neutral",
        description="Clone an expression onto another person's fitted neutral; the "
        "result is in the target neutral's frame.",
    )
    c.add_argument("--source-neutral", type=Path, required=True)
    c.add_argument("--source-expression", type=Path, required=True)
    c.add_argument("--target-neutral", type=Path, required=True)
    c.add_argument("--out", "-o", type=Path, required=True)
    c.add_argument(
        "--method",
        choices=CLONE_METHODS,
        default=DEFAULT_CLONE,
        help=f"cloning method (default {DEFAULT_CLONE})",
    )
    c.add_argument(
        "--intensity",
        type=float,
        default=1.0,
        help="0.5 is about a small smile made from a big one; above 1 exaggerates",
    )
    c.add_argument(
        "--template", "-t", default=None, help="template (default: recorded in the files)"
    )

    a = sub.add_parser(
        "analyse",
        help="analyse expressions (thesis chapter 4)",
        description="Motion of fitted expressions on the front (x, y) and side (z, "
        "y) planes: orientation, lengths, quadrants, per region and "
        "muscle; several people compared.",
    )
    a.add_argument(
        "--neutral",
        type=Path,
        action="append",
        default=[],
        help="a fitted neutral head (repeat, one per --expression or --motion)",
    )
    a.add_argument(
        "--expression",
        type=Path,
        action="append",
        default=[],
        help="the fitted expression head of the --neutral at the same place",
    )
    a.add_argument(
        "--motion",
        type=Path,
        action="append",
        default=[],
        help="motion vectors from ./mimic expression, instead of --expression",
    )
    a.add_argument(
        "--heads",
        type=Path,
        help="a folder of fitted heads PERSON_EXPRESSION.ply "
        "(or PERSON/EXPRESSION.ply): every expression of "
        "every person against the person's neutral",
    )
    a.add_argument("--out", "-o", type=Path, required=True, help="the folder to write into")
    a.add_argument(
        "--min-motion-mm",
        type=float,
        default=None,
        help="in-plane motion below this is still (default " f"{DEFAULT_MIN_MOTION_MM:g})",
    )
    a.add_argument(
        "--length-scale-mm",
        type=float,
        help="full scale of the length maps (default: the 99th percentile of the "
        "lengths shown together)",
    )
    a.add_argument(
        "--regions",
        help="comma-separated regions to analyse (default: the face and every muscle)",
    )
    a.add_argument("--no-figures", action="store_true", help="no plots")
    a.add_argument(
        "--template", "-t", default=None, help="template (default: recorded in the files)"
    )

    b = sub.add_parser(
        "batch",
        help="fit, compare and analyse a whole database of people",
        description="Fits every neutral, then every expression from its neutral, computes the "
        "motion vectors, clones every expression onto every other person's neutral, analyses "
        "every expression and compares the people. Resumable: an item is redone only when an "
        "input's content or an option changed.",
    )
    b.add_argument(
        "database",
        type=Path,
        help="a folder of PERSON/EXPRESSION.ply or PERSON_EXPRESSION.ply scans with their "
        "_landmarks.json, or a database.csv/.json manifest",
    )
    b.add_argument("--out", "-o", type=Path, required=True, help="the folder to write into")
    b.add_argument(
        "--jobs", "-j", type=int, default=1, help="items run at once on this machine (default 1)"
    )
    b.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask cluster, tcp://HOST:PORT")
    _subdivisions_argument(b, " of every head")
    b.add_argument("--method", choices=sorted(METHODS), default=None, help="fitting method")
    b.add_argument(
        "--clone-method",
        choices=CLONE_METHODS,
        default=DEFAULT_CLONE,
        help=f"cloning method of the exchange (default {DEFAULT_CLONE})",
    )
    b.add_argument("--no-exchange", action="store_true", help="no clones between people")
    b.add_argument(
        "--no-tracking",
        action="store_true",
        help="do not follow the skin's colour from each neutral's scan to its expressions",
    )
    b.add_argument("--only", metavar="PERSON,...", help="run only these people's items")
    b.add_argument("--no-figures", action="store_true", help="no plots")
    b.add_argument("--force", action="store_true", help="redo every item, even up to date ones")
    b.add_argument(
        "--min-motion-mm",
        type=float,
        default=None,
        help=f"in-plane motion below this is still (default {DEFAULT_MIN_MOTION_MM:g})",
    )
    b.add_argument(
        "--blend",
        type=Path,
        help="inside Blender: also save a scene of every head, expression key and analysis map",
    )
    b.add_argument(
        "--accept-poor",
        action="store_true",
        help="exit 0 when fits are judged poor but nothing failed (exit 3)",
    )
    b.add_argument("--quiet", "-q", action="store_true", help="no progress")

    s = sub.add_parser("subdivide", help="Loop-subdivide a triangle mesh")
    s.add_argument("mesh", type=Path)
    s.add_argument("--level", type=int, required=True, choices=range(4), metavar="N")
    s.add_argument("--out", "-o", type=Path, required=True)

    sub.add_parser("templates", help="list the shipped templates")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    command = {
        "fit": _fit,
        "register": _register,
        "subdivide": _subdivide,
        "templates": _templates,
        "expression": _expression,
        "clone": _clone,
        "analyse": _analyse,
        "batch": _batch,
    }[args.command]
    try:
        return command(args)
    except Exception as e:  # noqa: BLE001 - sorted into the exit statuses below
        code = classify(e)
        if code == EXIT_BUG:
            traceback.print_exc()
            print(
                f"mimic {args.command}: internal error (a bug; please report it with the "
                f"traceback above): {type(e).__name__}: {e}",
                file=sys.stderr,
            )
        elif isinstance(e, MemoryError):
            print(
                f"mimic {args.command}: error: out of memory ({e or 'MemoryError'}); close "
                "other programs, or ask for less (a lower --subdivisions level)",
                file=sys.stderr,
            )
        else:
            print(f"mimic {args.command}: error: {e}", file=sys.stderr)
        return code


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
    check_outputs(
        {"--out": args.out, "--report": args.report},
        {
            "the scan": args.scan,
            "--landmarks": args.landmarks,
            "--neutral": args.neutral,
            "--neutral-scan": args.neutral_scan,
        },
    )
    person, expression = person_and_expression(args.scan, args.person, args.expression)
    template = load_template(args.template)
    scan = read_mesh(args.scan)
    lm = read_landmarks(args.landmarks)
    neutral = None
    if args.neutral:
        neutral_mesh = read_mesh(args.neutral)
        _same_template([neutral_mesh], [args.neutral], template)
        neutral = neutral_mesh.vertices
    neutral_scan = read_mesh(args.neutral_scan) if args.neutral_scan else None
    t_read = (time.perf_counter() - t0) * 1e3
    options = FitOptions(
        method=args.method,
        subdivisions=args.subdivisions,
        neutral=neutral,
        neutral_scan=neutral_scan,
        landmarks_used=_landmark_names(args.landmarks_used, template, lm.names),
        registration_landmarks=_landmark_names(args.registration_landmarks, template),
        kernel=args.kernel,
        length_scale=args.length_scale,
        regularization=args.regularization,
        until=args.until,
    )
    bar = None if args.quiet else TerminalBar(f"fit {args.scan.name} ")
    result = fit(scan, lm, template, options, progress=bar)
    t1 = time.perf_counter()
    # What the head's report says of where it came from, with or without a verdict.
    record = dict(
        frame=args.frame,
        scan=scan,
        scan_path=args.scan,
        landmarks_path=args.landmarks,
        output_path=args.out,
        timings_ms={"read": t_read},
    )
    mesh, doc, verdict = judged_fit(result, person=person, expression=expression, **record)
    write_mesh(args.out, mesh)
    t_write = (time.perf_counter() - t1) * 1e3
    if args.report:
        if doc is None:  # stopped before the dense stage: no quality, no verdict
            doc = fit_report(result, **record)
            doc["head"] = {"person": person, "expression": expression, **mesh.meta}
            doc["verdict"] = None
        doc["timings_ms"]["write"] = round(t_write, 3)
        write_report(args.report, doc)
    reg = result.registration
    outliers = result.landmark_check.inconsistent if result.landmark_check else []
    print(
        f"{args.out}: {len(result.vertices)} vertices ({args.frame} frame); scale "
        f"{reg.scale:.4g} mm per scan unit ({reg.detected_units})"
        + (f"; outlying landmarks: {', '.join(outliers)}" if outliers else "")
    )
    for w in reg.warnings:
        print(f"warning: {w}", file=sys.stderr)
    if verdict is None:
        return EXIT_OK
    if verdict.ok:
        print(verdict.summary)
        return EXIT_OK
    print(f"warning: {verdict.summary}", file=sys.stderr)
    for problem in verdict.problems[1:]:
        print(f"warning: also, {problem}", file=sys.stderr)
    return EXIT_OK if args.accept_poor else EXIT_POOR


def _same_template(meshes, paths, template=None):
    """The template the fitted heads in these files were made with (see template_of)."""
    return template_of({str(p): m.meta.get("template") for m, p in zip(meshes, paths)}, template)


def _expression(args) -> int:
    check_outputs({"--out": args.out}, {"--neutral": args.neutral, "--expression": args.expression})
    neutral, expression = read_mesh(args.neutral), read_mesh(args.expression)
    template = _same_template(
        [neutral, expression],
        [args.neutral, args.expression],
        load_template(args.template) if args.template else None,
    )
    mv = motion_vectors(
        neutral.vertices,
        expression.vertices,
        template,
        stabilise=not args.no_stabilise,
        confine=not args.whole_head,
    )
    write_atomic(args.out, motion_file(mv))
    d = mv.as_dict()
    print(
        f"{args.out}: {d['vertices']} motion vectors in the neutral's frame; length median "
        f"{d['length_median']:.2f}, p95 {d['length_p95']:.2f}; stabilisation turned the head "
        f"{d['stabilisation']['rotation_deg']:.2f} degrees (plain subtraction differs by "
        f"{d['unstabilised_difference_median']:.2f} median)"
    )
    return 0


def _clone(args) -> int:
    paths = [args.source_neutral, args.source_expression, args.target_neutral]
    check_outputs(
        {"--out": args.out},
        dict(zip(("--source-neutral", "--source-expression", "--target-neutral"), paths)),
    )
    meshes = [read_mesh(p) for p in paths]
    template = _same_template(
        meshes, paths, load_template(args.template) if args.template else None
    )
    sn, se, tn = meshes
    out = clone(
        sn.vertices,
        se.vertices,
        tn.vertices,
        template,
        method=args.method,
        intensity=validate.scalar("intensity", args.intensity),
    )
    write_mesh(args.out, Mesh(out, tn.faces, dict(tn.meta)))
    moved = np.linalg.norm(out - tn.vertices, axis=1)
    print(
        f"{args.out}: {len(out)} vertices in the target's frame ({args.method}, intensity "
        f"{args.intensity:g}); displacement median {np.median(moved):.2f}, max {moved.max():.2f}"
    )
    return 0


def _analysis_items(args) -> list[tuple[Path, Path, str]]:
    """(neutral, expression or motion file, "head" or "motion") for each expression asked for."""
    items = []
    if args.heads:
        if not args.heads.is_dir():
            raise InputError(f"--heads {args.heads} is not a folder")
        found: dict[str, dict[str, Path]] = {}
        for p in sorted(args.heads.rglob("*")):
            if p.is_file() and p.suffix.lower() in (".ply", ".obj") and not p.name.startswith("."):
                rel = p.relative_to(args.heads)
                person, expression = (
                    (rel.parts[0], p.stem)
                    if len(rel.parts) > 1
                    else person_and_expression(p, None, None)
                )
                if person and expression:
                    found.setdefault(person, {})[expression] = p
        for person, heads in sorted(found.items()):
            if "neutral" not in heads:
                raise InputError(f"--heads: {person} has no neutral head among {', '.join(heads)}")
            items += [
                (heads["neutral"], h, "head") for e, h in sorted(heads.items()) if e != "neutral"
            ]
        if not items:
            raise InputError(
                f"--heads {args.heads} holds no PERSON_EXPRESSION heads besides neutrals"
            )
        return items
    given = [(p, "head") for p in args.expression] + [(p, "motion") for p in args.motion]
    if not args.neutral or not given:
        raise InputError("give --neutral with --expression (or --motion), or --heads FOLDER")
    if len(args.neutral) != len(given):
        raise InputError(
            f"{len(args.neutral)} --neutral for {len(given)} --expression/--motion: "
            "give one neutral for each"
        )
    return [(n, p, kind) for n, (p, kind) in zip(args.neutral, given)]


def _analyse(args) -> int:
    from .analysis import (
        analyse_heads,
        analyse_motion_of,
        compare,
        comparison_csv,
        csv_bytes,
        csv_rows,
        length_scale,
        write_analysis,
    )

    items = _analysis_items(args)
    inputs = {f"input {k}": p for k, item in enumerate(items) for p in item[:2]}
    if args.out.exists() and not args.out.is_dir():
        raise InputError(f"--out {args.out} is a file; give a folder")
    check_outputs({"--out": args.out / "analysis.json"}, inputs)
    regions = [r.strip() for r in args.regions.split(",")] if args.regions else None
    analyses = []
    for neutral_path, path, kind in items:
        neutral = read_mesh(neutral_path)
        person, _ = person_and_expression(neutral_path, neutral.meta.get("person"), None)
        options = dict(min_motion_mm=args.min_motion_mm, regions=regions)
        if kind == "head":
            expression = read_mesh(path)
            template = _same_template(
                [neutral, expression],
                [neutral_path, path],
                load_template(args.template) if args.template else None,
            )
            a = analyse_heads(
                neutral.vertices,
                expression.vertices,
                template,
                neutral_meta=neutral.meta,
                **options,
            )
            _, name = person_and_expression(path, None, expression.meta.get("expression"))
        else:
            template = _same_template(
                [neutral], [neutral_path], load_template(args.template) if args.template else None
            )
            try:
                motion = np.load(path)["motion_vectors"]
            except (OSError, KeyError, ValueError) as e:
                raise InputError(
                    f"{path}: not motion vectors from ./mimic expression ({e})"
                ) from None
            a = analyse_motion_of(
                neutral.vertices, motion, template, neutral_meta=neutral.meta, **options
            )
            _, name = person_and_expression(path, None, None)
        a.neutral, a.expression, a.person = str(neutral_path), name, person
        analyses.append(a)
    scale = length_scale(analyses, args.length_scale_mm)
    single = len(analyses) == 1
    written = []
    for a in analyses:
        folder = (
            args.out
            if single
            else args.out / (a.person or "person") / (a.expression or "expression")
        )
        write_analysis(folder, a, scale)
        written.append(folder)
        for w in a.warnings:
            print(f"warning: {a.person} {a.expression}: {w}", file=sys.stderr)
    comparison = compare(analyses)
    if not single:
        write_atomic(
            args.out / "muscles.csv", csv_bytes([r for a in analyses for r in csv_rows(a)])
        )
        write_atomic(
            args.out / "comparison.json",
            json_bytes(comparison),
        )
        write_atomic(args.out / "comparison.csv", comparison_csv(comparison))
    if not args.no_figures and not _have_matplotlib():
        print(
            "warning: no plots: matplotlib is not installed for this Python (Debian: "
            "python3-matplotlib); the figures' data are in the files",
            file=sys.stderr,
        )
    elif not args.no_figures:
        from .analysis_plots import lengths, rose

        figures = args.out / "figures"
        for expression in sorted({a.expression for a in analyses}):
            group = [a for a in analyses if a.expression == expression]
            if any(f"{m}_L" in group[0].statistics for m in ("zygomaticus_major",)):
                rose(group, figures / f"rose_{expression}.png")
            if any(r != "analysis" for r in group[0].statistics):
                lengths(comparison, figures / f"lengths_{expression}.png", expression)
    for a, folder in zip(analyses, written):
        print(
            f"{folder}: {a.person} {a.expression}: {len(a.statistics)} regions"
            + (f"; {_face_summary(a.statistics['analysis'])}" if "analysis" in a.statistics else "")
        )
    if not single:
        print(
            f"{args.out / 'comparison.json'}: {len(analyses)} expressions compared; "
            f"{len(comparison['conclusions'])} conclusions"
        )
    return EXIT_OK


def _face_summary(face) -> str:
    """One line of a face's front-plane quadrants and its mean lengths."""
    shares = ", ".join(
        f"{q} {v:.2f}" for q, v in zip(("Q1", "Q2", "Q3", "Q4", "still"), face.front.quadrants)
    )
    return (
        f"face, front plane: {shares}; mean length {face.front.absolute.mean:.2f} mm on the "
        f"front plane, {face.side.absolute.mean:.2f} on the side"
    )


def _have_matplotlib() -> bool:
    import importlib.util

    return importlib.util.find_spec("matplotlib") is not None


def _batch(args) -> int:
    from .batch import BatchOptions, BatchProgress, describe, run_batch
    from .database import read_database

    if args.blend is not None and "bpy" not in sys.modules:
        raise InputError(
            "--blend needs Blender: run blender -b --python mimic -- batch ... --blend FILE"
        )
    if args.blend is not None:
        check_outputs({"--blend": args.blend})
    database = read_database(args.database)
    only = [p.strip() for p in args.only.split(",") if p.strip()] if args.only else None
    options = BatchOptions(
        method=args.method,
        subdivisions=args.subdivisions,
        clone_method=args.clone_method,
        exchange=not args.no_exchange,
        tracking=not args.no_tracking,
        min_motion_mm=args.min_motion_mm,
        figures=not args.no_figures,
        force=args.force,
        only=only,
    )
    if only:
        database.only(only)  # names an unknown person before any work
    result = run_batch(
        database,
        args.out,
        options,
        jobs=args.jobs,
        scheduler=args.scheduler,
        progress=None if args.quiet else BatchProgress(),
    )
    print(describe(result, args.out))
    if args.blend is not None and not result.stopped:
        from importlib import import_module

        scene = import_module(__package__.rpartition(".")[0] + ".database_scene")
        scene.build_scene(args.out, args.blend)
        print(f"{args.blend}: the database's scene")
    code = result.exit_code
    if result.stopped:
        return 130
    return EXIT_OK if code == EXIT_POOR and args.accept_poor else code


def _register(args) -> int:
    check_outputs(
        {"--out": args.out, "--report": args.report},
        {"the scan": args.scan, "--landmarks": args.landmarks},
    )
    template = load_template(args.template)
    scan = read_mesh(args.scan)
    landmarks = read_landmarks(args.landmarks)
    reg = register(landmarks, template, robust=not args.plain)
    check_landmarks_on_scan(scan, landmarks.subset(reg.names), reg)
    write_mesh(args.out, Mesh(reg.to_template(scan.vertices), scan.faces))
    if args.report:
        write_report(args.report, reg.as_dict())
    print(
        f"{args.out}: scale {reg.scale:.4g} mm per scan unit ({reg.detected_units}), "
        f"rms {np.sqrt(np.mean(reg.residuals ** 2)):.2f} mm"
    )
    return 0


def _subdivide(args) -> int:
    check_outputs({"--out": args.out}, {"the mesh": args.mesh})
    mesh = read_mesh(args.mesh)
    loop = core.LoopSubdivision(
        mesh.num_vertices, mesh.faces, validate.integer("level", args.level, low=0, high=3)
    )
    write_mesh(args.out, Mesh(loop.refine(mesh.vertices), loop.refined_faces))
    print(f"{args.out}: {loop.num_refined_vertices} vertices")
    return 0


def _templates(args) -> int:
    for name in available_templates():
        t = load_template(name)
        print(
            f"{name}: {t.num_vertices} vertices, {len(t.landmark_names)} landmarks, regions "
            f"{', '.join(sorted(t.regions))}"
        )
    return 0


if __name__ == "__main__":  # python -m mimic.operators.cli (the add-on's Database panel)
    sys.exit(main())
