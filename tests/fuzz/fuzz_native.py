#!/usr/bin/env python3
"""Structured random calls of every entry point of Mimic's native module, to show that no input
crashes or hangs the process (a crash inside Blender takes the artist's unsaved scene with it).

Each call is built from a small valid case (a mesh, its topology, a scan, landmarks) with some of
its arguments spoiled the ways callers spoil them: indices far or just out of range, negative or
beyond 32 bits, floats where indices belong, empty arrays, NaN, infinities and huge finite
values, wrong shapes, dtypes and layouts, zero, negative and enormous counts. A call may return or
raise; it may not kill the process or run for long.

The calls run in batches, each batch in a child process that writes the case it is about to run
before running it. When a child dies (a signal, an abort) or stops making progress for
`--hang-seconds`, the parent records that case (entry point, seed, call number and its arguments
as text) in the crash folder and starts the next batch after it.

    python3 tests/fuzz/fuzz_native.py --calls 1000000 --jobs 2     # the full campaign
    python3 tests/fuzz/fuzz_native.py --calls 2000                 # what the test suite runs

It prints a table per entry point (calls, returned, each exception type, crashes, hangs, the
slowest call) and exits 1 if anything crashed or hung.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


# ---------------------------------------------------------------------------------------------
# Valid cases


def grid(rng, m=None):
    """An m x m grid of vertices on a gently curved sheet, two triangles per cell: a surface
    with a boundary, like a scan."""
    m = m or int(rng.integers(3, 7))
    u, v = np.meshgrid(np.linspace(-1, 1, m), np.linspace(-1, 1, m))
    z = 0.2 * (u**2 + v**2) + 0.01 * rng.standard_normal(u.shape)
    vertices = np.stack([u.ravel(), v.ravel(), z.ravel()], 1) * 10.0
    tris = []
    for i in range(m - 1):
        for j in range(m - 1):
            a, b, c, d = i * m + j, i * m + j + 1, (i + 1) * m + j, (i + 1) * m + j + 1
            tris += [[a, b, d], [a, d, c]]
    return vertices, np.array(tris, np.int32)


# ---------------------------------------------------------------------------------------------
# Spoilers: each takes a valid argument and returns a bad (or awkward) one.


def spoil_points(rng, a):
    a = np.array(a, np.float64)
    n = len(a)
    k = int(rng.integers(0, 14))
    if k == 0:
        return np.zeros((0, 3))
    if k == 1 and n:
        a[rng.integers(n), rng.integers(3)] = np.nan
    elif k == 2 and n:
        a[rng.integers(n), rng.integers(3)] = np.inf * rng.choice([-1, 1])
    elif k == 3 and n:
        a[rng.integers(n), rng.integers(3)] = rng.choice([1e154, 1e300, -1e200, 1e38, 1e10])
    elif k == 4:
        return a[:, :2].copy()
    elif k == 5:
        return np.concatenate([a, a[:, :1]], 1)
    elif k == 6:
        return a[: max(0, n - int(rng.integers(1, 3)))]
    elif k == 7:
        return np.concatenate([a, a[:2]])
    elif k == 8:
        return a.astype(np.float32)
    elif k == 9:
        return np.asfortranarray(a)
    elif k == 10:
        return a.ravel()
    elif k == 11:
        return a.tolist()
    elif k == 12:
        return np.zeros((n, 3))  # every point in one place: degenerate
    return a * rng.choice([1e-300, 1e8, -1.0])


def spoil_indices(rng, t, n):
    t = np.array(t, np.int64)
    f = len(t)
    k = int(rng.integers(0, 12))
    if k == 0:
        return np.zeros((0, 3), np.int32)
    if k == 1 and f:
        t[rng.integers(f), rng.integers(3)] = n  # just past the end
    elif k == 2 and f:
        t[rng.integers(f), rng.integers(3)] = -1
    elif k == 3 and f:
        t[rng.integers(f), rng.integers(3)] = rng.choice([2**31 - 1, 10**9, -(2**31)])
    elif k == 4 and f:
        t[rng.integers(f), rng.integers(3)] = 2**32 + int(rng.integers(3))  # wraps in int32
    elif k == 5:
        return t.astype(np.float64) + rng.choice([0.0, 0.5])
    elif k == 6:
        return t[:, :2].copy()
    elif k == 7:
        return np.concatenate([t, t[:, :1]], 1).astype(np.int32)
    elif k == 8 and f:
        t[rng.integers(f)] = t[rng.integers(f)][0]  # a triangle of one vertex
    elif k == 9:
        return t.astype(np.uint64)
    elif k == 10:
        return t.tolist()
    return t.astype(np.int32)


def spoil_count(rng, x):
    return int(rng.choice([0, -1, 1, 2, 2**31 - 1, -(2**31), 10**6, 10**4, x]))


def spoil_scalar(rng, x):
    return float(rng.choice([np.nan, np.inf, -np.inf, 0.0, -1.0, 1e300, 1e-300, x]))


def spoil_mask(rng, m):
    m = np.array(m, bool)
    k = int(rng.integers(0, 6))
    if k == 0:
        return np.zeros(0, bool)
    if k == 1:
        return np.zeros_like(m)
    if k == 2:
        return np.ones(len(m) + 1, bool)
    if k == 3:
        return m.astype(np.float64)
    if k == 4:
        return ~m
    return np.ones_like(m)


def maybe(rng, p, spoil, value, *args):
    return spoil(rng, value, *args) if rng.random() < p else value


# ---------------------------------------------------------------------------------------------
# One generator per entry point: (name, build(rng, core) -> callable with no arguments). The
# callable holds its arguments so that a crash report can print them.


def _scan(core, rng):
    v, t = grid(rng, 6)
    return core.TriangleBvh(v, t), v, t


def entries(core):
    P = 0.35  # how often each argument is spoiled

    def mesh(rng):
        v, t = grid(rng)
        return maybe(rng, P, spoil_points, v), maybe(rng, P, spoil_indices, t, len(v)), v, t

    def e_similarity(rng):
        s = maybe(rng, P, spoil_scalar, 1.0)
        r = maybe(rng, P, spoil_points, np.eye(3))
        x = maybe(rng, P, spoil_points, np.zeros((1, 3)))
        x = x.ravel() if isinstance(x, np.ndarray) else x
        pts = maybe(rng, P, spoil_points, rng.standard_normal((5, 3)))

        def call():
            tr = core.SimilarityTransform(s, r, x)
            tr.apply(pts), tr.inverse().matrix()

        return call

    def e_procrustes(rng):
        a = rng.standard_normal((int(rng.integers(1, 8)), 3))
        b = maybe(rng, P, spoil_points, a @ np.diag([1, -1, 1]) + 1)
        a = maybe(rng, P, spoil_points, a)
        w = maybe(
            rng,
            0.5,
            lambda r, x: x[: int(r.integers(0, len(x) + 2))] * r.choice([1, -1, np.nan]),
            np.ones(len(a) if hasattr(a, "__len__") else 1),
        )
        robust = rng.random() < 0.5
        its = maybe(rng, P, spoil_count, 30)
        c = maybe(rng, P, spoil_scalar, 4.685)

        def call():
            if robust:
                core.robust_procrustes(
                    a, b, w, True, bool(rng.random() < 0.2), c, 4.0, 0.0, 1e-9, its
                )
            else:
                core.procrustes(a, b, w, True, False)

        return call

    def e_rbf(rng):
        c = rng.standard_normal((int(rng.integers(1, 10)), 3)) * 10
        d = maybe(rng, P, spoil_points, rng.standard_normal(c.shape))
        c = maybe(rng, P, spoil_points, c)
        kernel = (
            str(rng.choice(core.rbf_kernel_names() + ["nope"])) if rng.random() < 0.3 else "thesis"
        )
        ls = maybe(rng, P, spoil_scalar, 1.0)
        reg = maybe(rng, P, spoil_scalar, 0.0)
        q = maybe(rng, P, spoil_points, rng.standard_normal((6, 3)))

        def call():
            w = core.RbfWarp(c, d, kernel, ls, reg, bool(rng.random() < 0.5))
            w.apply(q), w.displacement(q), w.leave_one_out_errors()
            core.rbf_kernel_value(kernel, float(ls), float(ls))

        return call

    def e_loop(rng):
        bv, bt, v, t = mesh(rng)
        n = maybe(rng, P, spoil_count, len(v))
        level = maybe(rng, P, spoil_count, int(rng.integers(0, 3)))
        x = maybe(rng, P, spoil_points, v)

        def call():
            loop = core.LoopSubdivision(n, bt, level)
            loop.refine(x), loop.refine_linear(np.ones((len(v), 2)))

        return call

    def e_kdtree(rng):
        v = rng.standard_normal((int(rng.integers(1, 30)), 3))
        pts = maybe(rng, P, spoil_points, v)
        leaf = maybe(rng, P, spoil_count, 12)
        q = maybe(rng, P, spoil_points, rng.standard_normal((5, 3)))
        k = maybe(rng, P, spoil_count, 3)
        r = maybe(rng, P, spoil_scalar, 0.5)

        def call():
            tree = core.KdTree(pts, leaf)
            (
                tree.nearest(q),
                tree.knn(q, k),
                tree.radius(np.zeros(3) if rng.random() < 0.8 else np.full(3, np.nan), r),
            )

        return call

    def e_topology(rng):
        bv, bt, v, t = mesh(rng)
        n = maybe(rng, P, spoil_count, len(v))
        region = maybe(rng, P, spoil_mask, v[:, 0] > 0)
        limit = maybe(rng, P, spoil_scalar, 5.0)
        width = maybe(rng, P, spoil_count, 1)
        its = maybe(rng, P, spoil_count, 2)
        factor = maybe(rng, P, spoil_scalar, 0.5)

        def call():
            topo = core.MeshTopology(n, bt)
            topo.graph_laplacian(), topo.boundary_vertices
            core.distance_from_region(topo, bv, region, limit)
            core.border_ring(topo, region, width)
            core.border_smooth(bv, topo, region, its, width)
            core.laplacian_smooth(bv, topo, factor, its, region)
            core.taubin_smooth(bv, topo, factor, -0.53, its)

        return call

    def e_normals(rng):
        bv, bt, v, t = mesh(rng)
        other = maybe(rng, P, spoil_points, v + 0.1)

        def call():
            core.face_normals(bv, bt)
            core.vertex_normals(bv, bt)
            core.count_flipped_triangles(bv, other, bt)

        return call

    def e_bvh(rng):
        bv, bt, v, t = mesh(rng)
        q = maybe(rng, P, spoil_points, rng.standard_normal((7, 3)) * 10)
        d = maybe(rng, P, spoil_points, np.tile([0, 0, 1.0], (7, 1)))
        md = maybe(rng, P, spoil_scalar, np.inf)
        hints = maybe(
            rng,
            0.2,
            lambda r, x: x[: int(r.integers(0, 9))] * r.choice([1, -1, np.nan]),
            np.ones(7),
        )
        axis = maybe(rng, P, spoil_points, np.array([[0, 1.0, 0]]))

        def call():
            bvh = core.TriangleBvh(bv, bt)
            bvh.ray_cast(q, d, bool(rng.random() < 0.5), md)
            bvh.closest_points(q, md, hints)
            bvh.prepare(True, True)
            a = np.ravel(axis) if isinstance(axis, np.ndarray) else axis
            core.cylindrical_projection(bvh, q, np.zeros(3), a, md)
            core.normal_projection(bvh, q, d, md)

        return call

    def e_matches(rng):
        bvh, v, t = _scan(core, rng)
        q = v + 0.1 * rng.standard_normal(v.shape)
        hits = bvh.closest_points(maybe(rng, P, spoil_points, q) if rng.random() < 0.2 else q)
        normals = maybe(rng, P, spoil_points, bvh.vertex_normals)
        md = maybe(rng, P, spoil_scalar, 2.0)
        opts = core.RejectionOptions(
            max_distance=maybe(rng, P, spoil_scalar, 5.0),
            max_normal_angle_deg=maybe(rng, P, spoil_scalar, 60.0),
            reject_boundary=bool(rng.random() < 0.5),
        )
        cand = maybe(rng, P, spoil_mask, np.ones(len(v), bool))
        topo_tris = maybe(rng, 0.2, spoil_indices, t, len(v))
        passes = maybe(rng, P, spoil_count, 30)
        verts = maybe(rng, P, spoil_points, q)

        def call():
            o = core.scan_orientation(hits, normals, md)
            core.reject_matches(hits, normals, o, opts, cand)
            topo = core.MeshTopology(len(v), topo_tris)
            core.snap_to_surface(verts, topo, bvh, o, opts, cand, passes)

        return call

    def e_unfold(rng):
        v, t = grid(rng)
        after = v.copy()
        after[len(v) // 2] += [0, 0, 30.0]  # a spike that turns triangles over
        before = maybe(rng, P, spoil_points, v)
        after = maybe(rng, P, spoil_points, after)
        rounds = maybe(rng, P, spoil_count, 4)
        rings = maybe(rng, P, spoil_count, 2)

        def call():
            topo = core.MeshTopology(len(v), t)
            core.unfold(after, before, topo, rounds)
            core.keep_unfolded_at_folds(before, after, v, topo, rings, rounds)

        return call

    def e_harmonic(rng):
        v, t = grid(rng)
        band = maybe(rng, P, spoil_mask, np.abs(v[:, 0]) < 5)
        values = maybe(rng, P, spoil_points, rng.standard_normal((len(v), 3)))

        def call():
            topo = core.MeshTopology(len(v), t)
            h = core.HarmonicExtension(topo, band)
            h.apply(values)

        return call

    def e_icp(rng):
        bvh, sv, st = _scan(core, rng)
        v, t = grid(rng)
        v = v + [0, 0, 0.5]
        init = maybe(rng, P, spoil_points, v)
        ref = maybe(rng, P, spoil_points, v)
        corners = maybe(rng, P, spoil_indices, np.array([[0, 1, 2]], np.int32), len(v))
        weights = maybe(rng, P, spoil_points, np.array([[1.0, 0, 0]]))
        targets = maybe(rng, P, spoil_points, v[:1])
        cand = maybe(rng, P, spoil_mask, np.ones(len(v), bool))
        o = core.NonrigidIcpOptions()
        if rng.random() < P:
            o.stiffness = [float(spoil_scalar(rng, 1.0)) for _ in range(int(rng.integers(0, 4)))]
        if rng.random() < P:
            o.iterations_per_stage = spoil_count(rng, 2)
        else:
            o.iterations_per_stage = 1
        if rng.random() < P:
            o.landmark_weight = spoil_scalar(rng, 1.0)
        if rng.random() < P:
            o.point_to_plane = spoil_scalar(rng, 1.0)
        n = maybe(rng, P, spoil_count, len(v))
        tris = maybe(rng, P, spoil_indices, t, len(v))

        def call():
            icp = core.NonrigidIcp(n, tris)
            icp.fit(init, ref, bvh, corners, weights, targets, cand, o)

        return call

    def e_model(rng):
        bvh, sv, st = _scan(core, rng)
        v, t = grid(rng)
        k = int(rng.integers(0, 4))
        basis = rng.standard_normal((3 * len(v), k)).astype(np.float32)
        if rng.random() < P and k:
            basis = [
                basis[:-1],
                basis.astype(np.float64),
                np.full_like(basis, np.nan),
                basis[:, :0],
            ][int(rng.integers(4))]
        vec = lambda x: maybe(
            rng, P, lambda r, a: a[: int(r.integers(0, len(a) + 2))] * r.choice([1, np.nan]), x
        )  # noqa: E731
        o = core.ShapeModelFitOptions()
        o.iterations = maybe(rng, P, spoil_count, 2)
        args = (
            maybe(rng, P, spoil_points, v),
            basis,
            vec(np.ones(k)),
            vec(np.ones(k)),
            vec(-np.ones(k)),
            vec(np.ones(k)),
            maybe(rng, P, spoil_indices, t, len(v)),
            maybe(rng, P, spoil_mask, np.ones(len(v), bool)),
            bvh,
            maybe(rng, P, spoil_indices, np.array([[0, 1, 2]], np.int32), len(v)),
            np.array([[1.0, 0, 0]]),
            v[:1],
        )
        h = maybe(rng, P, spoil_points, np.eye(3))
        g = maybe(rng, P, lambda r, a: a[: int(r.integers(0, 4))], np.ones(3))

        def call():
            try:
                core.bounded_least_squares(
                    h, np.ravel(g) if isinstance(g, np.ndarray) else g, -np.ones(3), np.ones(3)
                )
            except (ValueError, TypeError):
                pass
            core.bounded_least_squares(np.zeros((0, 0)), np.zeros(0), np.zeros(0), np.zeros(0))
            core.fit_shape_model(*args, o)

        return call

    def e_expression(rng):
        v, t = grid(rng)
        e = v + rng.standard_normal(v.shape) * 0.1
        region = maybe(rng, P, spoil_mask, np.ones(len(v), bool))
        nv, ev = maybe(rng, P, spoil_points, v), maybe(rng, P, spoil_points, e)
        tris = maybe(rng, P, spoil_indices, t, len(v))
        w = maybe(rng, P, spoil_scalar, 1.0)
        intensity = maybe(rng, P, spoil_scalar, 1.0)

        def call():
            core.align_on_region(nv, ev, region, bool(rng.random() < 0.5))
            core.motion_vectors(nv, ev, region, bool(rng.random() < 0.5))
            topo = core.MeshTopology(len(v), t)
            core.clone_thesis(
                nv,
                ev - v if isinstance(ev, np.ndarray) and ev.shape == v.shape else ev,
                ev,
                topo,
                intensity,
                0.5,
            )
            dt = core.DeformationTransfer(nv, tris, region, w, 0.0)
            dt.transfer(v, ev, intensity)

        return call

    def e_analysis(rng):
        v, t = grid(rng)
        motion = maybe(rng, P, spoil_points, rng.standard_normal(v.shape) * 2)
        opts = (maybe(rng, P, spoil_scalar, 0.5), maybe(rng, P, spoil_scalar, 3.0))
        region = maybe(rng, P, spoil_mask, v[:, 0] > 0)
        mirror = np.arange(len(v))[::-1].copy()
        if rng.random() < P:
            mirror = (
                maybe(rng, 1.0, spoil_indices, mirror[:, None].repeat(3, 1), len(v))[:, 0]
                if rng.random() < 0.5
                else mirror[: int(rng.integers(0, len(v)))]
            )

        def call():
            o = core.MotionAnalysisOptions(*opts)
            a = core.analyse_motion(motion, o)
            core.region_statistics(a, region)
            core.motion_symmetry(motion, np.asarray(mirror), region)

        return call

    return {name[2:]: fn for name, fn in locals().items() if name.startswith("e_")}


# ---------------------------------------------------------------------------------------------
# The child: runs calls [start, stop) of one seed, writing each case's number before it runs.


def child(seed: int, start: int, stop: int, progress: str) -> None:
    """Runs calls [start, stop) of `seed`. Before each call it writes "i entry" to `progress`,
    after it "i entry outcome seconds", line-buffered, so that the parent knows every outcome
    and, when the child dies, the call that killed it."""
    sys.path.insert(0, str(Path(os.environ.get("MIMIC_BUILD_DIR", ROOT / "build"))))
    from mimic import _core as core

    table = entries(core)
    names = sorted(table)
    with open(progress, "a", buffering=1) as log:
        for i in range(start, stop):
            rng = np.random.default_rng([seed, i])
            name = names[int(rng.integers(len(names)))]
            log.write(f"{i} {name}\n")
            t0 = time.perf_counter()
            try:
                call = table[name](rng)
                call()
                outcome = "returned"
            except Exception as e:  # noqa: BLE001 - every exception type is counted
                outcome = type(e).__name__
            log.write(f"{i} {name} {outcome} {time.perf_counter() - t0:.6f}\n")


def describe(seed: int, i: int) -> str:
    """The arguments of call i of `seed`, as text, for a crash report."""
    sys.path.insert(0, str(Path(os.environ.get("MIMIC_BUILD_DIR", ROOT / "build"))))
    from mimic import _core as core

    rng = np.random.default_rng([seed, i])
    names = sorted(entries(core))
    name = names[int(rng.integers(len(names)))]
    call = entries(core)[name](rng)
    cells = call.__closure__ or ()
    np.set_printoptions(threshold=50, edgeitems=3)
    parts = []
    for var, cell in zip(call.__code__.co_freevars, cells):
        try:
            value = cell.cell_contents
        except ValueError:
            continue
        if var in ("core", "rng"):
            continue
        if (
            hasattr(value, "__class__")
            and type(value).__module__.endswith("_core")
            and not callable(value)
        ):
            fields = {k: getattr(value, k) for k in dir(value) if not k.startswith("_")}
            value = f"{type(value).__name__}({fields})"
        parts.append(f"{var} = {value if isinstance(value, str) else repr(value)}")
    return f"{name}\n" + "\n".join(parts)


# ---------------------------------------------------------------------------------------------
# The parent: batches in child processes, crashes and hangs recorded.


def run_batch(seed, start, stop, hang_seconds, crash_dir):
    """Runs calls [start, stop); returns (counts, slowest, problems) where problems lists
    (kind, call number, entry)."""
    counts: dict[str, Counter] = defaultdict(Counter)
    slowest: dict[str, float] = defaultdict(float)
    problems = []
    with tempfile.TemporaryDirectory(prefix="mimic-fuzz-") as tmp:
        progress = os.path.join(tmp, "progress")
        while start < stop:
            open(progress, "w").close()
            env = dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"))
            p = subprocess.Popen(
                [sys.executable, __file__, "--child", str(seed), str(start), str(stop), progress],
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
            )
            size, last_change, kind = -1, time.monotonic(), None
            while True:
                try:
                    p.wait(timeout=0.2)
                    break
                except subprocess.TimeoutExpired:
                    pass
                now = os.path.getsize(progress)
                if now != size:
                    size, last_change = now, time.monotonic()
                elif time.monotonic() - last_change > hang_seconds:
                    p.kill()
                    p.wait()
                    kind = "hang"
                    break
            stderr = p.stderr.read().decode(errors="replace") if p.stderr else ""
            p.stderr.close()
            lines = Path(progress).read_text().splitlines()
            pending = None
            for line in lines:
                f = line.split()
                if len(f) == 4:
                    counts[f[1]][f[2]] += 1
                    slowest[f[1]] = max(slowest[f[1]], float(f[3]))
                    pending = None
                elif len(f) == 2:
                    pending = (int(f[0]), f[1])
            if kind is None and p.returncode == 0 and pending is None:
                break
            kind = kind or f"crash (exit {p.returncode})"
            i, name = pending if pending else (start, "?")
            counts[name][kind.split()[0]] += 1
            problems.append((kind, i, name))
            crash_dir.mkdir(parents=True, exist_ok=True)
            (crash_dir / f"{kind.split()[0]}-seed{seed}-call{i}.txt").write_text(
                f"{kind}\npython3 {Path(__file__).name} --replay {seed} {i}\n\n"
                f"{describe(seed, i)}\n\nstderr:\n{stderr[-4000:]}\n"
            )
            start = i + 1
    return counts, slowest, problems


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=1, help="batches run side by side")
    ap.add_argument("--batch", type=int, default=20000, help="calls per child process")
    ap.add_argument("--hang-seconds", type=float, default=10.0)
    ap.add_argument("--crash-dir", type=Path, default=HERE / "crashes")
    ap.add_argument("--json", type=Path, help="also write the table here")
    ap.add_argument("--child", nargs=4, help=argparse.SUPPRESS)
    ap.add_argument(
        "--replay",
        nargs=2,
        type=int,
        metavar=("SEED", "CALL"),
        help="print call CALL of SEED and run it in this process",
    )
    args = ap.parse_args(argv)
    if args.child:
        seed, start, stop, progress = args.child
        child(int(seed), int(start), int(stop), progress)
        return 0
    if args.replay:
        seed, i = args.replay
        print(describe(seed, i))
        child(seed, i, i + 1, os.devnull)
        return 0

    t0 = time.monotonic()
    batches = [
        (args.seed, s, min(s + args.batch, args.calls), args.hang_seconds, args.crash_dir)
        for s in range(0, args.calls, args.batch)
    ]
    if args.jobs > 1:
        with mp.Pool(args.jobs) as pool:
            parts = pool.starmap(run_batch, batches)
    else:
        parts = [run_batch(*b) for b in batches]
    counts: dict[str, Counter] = defaultdict(Counter)
    slowest: dict[str, float] = defaultdict(float)
    problems = []
    for c, s, p in parts:
        for name, x in c.items():
            counts[name].update(x)
        for name, x in s.items():
            slowest[name] = max(slowest[name], x)
        problems += p
    outcomes = sorted({o for c in counts.values() for o in c} - {"returned", "crash", "hang"})
    cols = ["returned", *outcomes, "crash", "hang"]
    print(f"| entry point | calls | {' | '.join(cols)} | slowest (s) |")
    print("|---" * (len(cols) + 3) + "|")
    for name in sorted(counts):
        c = counts[name]
        print(
            f"| {name} | {sum(c.values())} | "
            + " | ".join(str(c.get(k, 0)) for k in cols)
            + f" | {slowest.get(name, 0):.3f} |"
        )
    total = Counter()
    for c in counts.values():
        total.update(c)
    print(
        f"| all | {sum(total.values())} | "
        + " | ".join(str(total.get(k, 0)) for k in cols)
        + f" | {max(slowest.values(), default=0):.3f} |"
    )
    crashes = sum(1 for k, _, _ in problems if k.startswith("crash"))
    hangs = sum(1 for k, _, _ in problems if k == "hang")
    print(
        f"{sum(total.values())} calls in {time.monotonic() - t0:.0f} s (seed {args.seed}): "
        f"{crashes} crashes, {hangs} hangs (over {args.hang_seconds:g} s)"
    )
    for kind, i, name in problems:
        print(f"  {kind}: {name}, call {i}; replay: {Path(__file__).name} --replay {args.seed} {i}")
    if args.json:
        args.json.write_text(
            json.dumps(
                {"counts": counts, "slowest": slowest, "crashes": crashes, "hangs": hangs}, indent=1
            )
        )
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
