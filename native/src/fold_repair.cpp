#include "mimic/fold_repair.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <string>
#include <vector>

#include "mimic/errors.h"
#include "mimic/harmonic_extension.h"
#include "mimic/normals.h"
#include "mimic/procrustes.h"
#include "mimic/region_distance.h"

namespace mimic {

Eigen::Index count_flipped_triangles(const PointsRef& reference, const PointsRef& deformed,
                                     const TrianglesRef& triangles) {
  if (reference.rows() != deformed.rows()) {
    throw InvalidInput(std::string{__func__} + ": reference has " +
                       std::to_string(reference.rows()) + " vertices but deformed has " +
                       std::to_string(deformed.rows()));
  }
  detail::require_triangle_indices(triangles, reference.rows(), __func__);
  const Points a = face_normals(reference, triangles);
  const Points b = face_normals(deformed, triangles);
  Eigen::Index flipped = 0;
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    if (!(a.row(f).dot(b.row(f)) > 0.0)) ++flipped;
  }
  return flipped;
}

namespace {

// Triangle f's edges from its first corner crossed: along its normal, twice its area.
Eigen::RowVector3d face_cross(const PointsRef& x, const Triangles& tris, Eigen::Index f) {
  const Eigen::RowVector3d a = x.row(tris(f, 0));
  return (x.row(tris(f, 1)) - a).cross(x.row(tris(f, 2)) - a);
}

// The triangles of `x` turned over against the reference's face normals: their count, with their
// corners flagged in `verts`.
Eigen::Index folded_vertices(const PointsRef& x, const Points& reference_normals,
                             const Triangles& tris, Mask& verts) {
  verts = Mask::Constant(x.rows(), false);
  Eigen::Index count = 0;
  for (Eigen::Index f = 0; f < tris.rows(); ++f) {
    // Each face's unit normal as face_normals makes it, without a copy of them all: a repair
    // counts its folds after every pass.
    const Eigen::RowVector3d c = face_cross(x, tris, f);
    const double len = c.norm();
    if (len > 0.0 && reference_normals.row(f).dot(c / len) > 0.0) continue;
    ++count;
    for (int k = 0; k < 3; ++k) verts[tris(f, k)] = true;
  }
  return count;
}

void check_unfold_input(const PointsRef& vertices, const PointsRef& reference,
                        const MeshTopology& topology, int rounds, const std::string& where,
                        const std::string& rounds_name, int fewest_rounds) {
  detail::require_topology_rows(vertices.rows(), topology, where);
  detail::require_iterations(rounds, where, rounds_name, fewest_rounds);
  detail::require_finite(vertices, where, "vertices");
  if (reference.rows() != vertices.rows()) {
    throw InvalidInput(where + ": the reference has " + std::to_string(reference.rows()) +
                       " vertices, the mesh " + std::to_string(vertices.rows()));
  }
}

UnfoldResult unfold_once(const PointsRef& vertices, const PointsRef& reference,
                         const MeshTopology& topology, int max_rounds) {
  const Triangles& tris = topology.triangles();
  const auto& nb = topology.neighbour_indices();
  const Points ref_normals = face_normals(reference, tris);
  const Eigen::Index n = vertices.rows();
  UnfoldResult out;
  out.vertices = vertices;
  out.moved = Mask::Constant(n, false);
  Mask folds;
  out.folded_before = folded_vertices(out.vertices, ref_normals, tris, folds);
  out.folded_after = out.folded_before;
  Eigen::Index best_folds = out.folded_before;
  Points best = out.vertices;
  Mask best_moved = out.moved;
  for (int round = 1; round <= max_rounds && out.folded_after > 0; ++round) {
    // The folds found so far and `round` rings around them.
    const Mask region = (rings_from_region(topology, folds, round).array() <= round).matrix();
    // Each connected part of the region takes a similarity copy of the reference, fitted to the
    // ring of vertices around it: a copy of the unfolded template cannot fold.
    std::vector<int> component(static_cast<size_t>(n), -1);
    int parts = 0;
    for (Eigen::Index seed = 0; seed < n; ++seed) {
      if (!region[seed] || component[static_cast<size_t>(seed)] >= 0) continue;
      std::vector<int> members{static_cast<int>(seed)}, ring;
      component[static_cast<size_t>(seed)] = parts;
      Mask in_ring = Mask::Constant(n, false);
      for (size_t q = 0; q < members.size(); ++q) {
        const int v = members[q];
        for (int k = topology.ring_begin(v); k < topology.ring_end(v); ++k) {
          const int u = nb[static_cast<size_t>(k)];
          if (region[u] && component[static_cast<size_t>(u)] < 0) {
            component[static_cast<size_t>(u)] = parts;
            members.push_back(u);
          } else if (!region[u] && !in_ring[u]) {
            in_ring[u] = true;
            ring.push_back(u);
          }
        }
      }
      ++parts;
      Points src(static_cast<Eigen::Index>(ring.size()), 3), dst(src.rows(), 3);
      for (size_t k = 0; k < ring.size(); ++k) {
        src.row(static_cast<Eigen::Index>(k)) = reference.row(ring[k]);
        dst.row(static_cast<Eigen::Index>(k)) = out.vertices.row(ring[k]);
      }
      SimilarityTransform t;
      try {
        t = procrustes(src, dst).transform;
      } catch (const InvalidInput&) {
        // Too small a ring to fit a rotation: carry the reference by the mean displacement.
        t.translation = (dst - src).colwise().mean().transpose();
      }
      for (int v : members) {
        out.vertices.row(v) =
            t.scale * reference.row(v) * t.rotation.transpose() + t.translation.transpose();
      }
    }
    out.moved = out.moved.array() || region.array();
    Mask now;
    out.folded_after = folded_vertices(out.vertices, ref_normals, tris, now);
    folds = folds.array() || now.array();
    if (out.folded_after < best_folds) {
      best_folds = out.folded_after;
      best = out.vertices;
      best_moved = out.moved;
    }
  }
  out.vertices = best;
  out.moved = best_moved;
  out.folded_after = best_folds;
  return out;
}

// `vertices` as a repair starts from them: nothing moved, their folds counted.
UnfoldResult unrepaired(const PointsRef& vertices, const Points& ref_normals,
                        const Triangles& tris) {
  UnfoldResult out;
  out.vertices = vertices;
  out.moved = Mask::Constant(vertices.rows(), false);
  Mask unused;
  out.folded_before = folded_vertices(vertices, ref_normals, tris, unused);
  out.folded_after = out.folded_before;
  return out;
}

// Each vertex's triangles, CSR.
struct Incidence {
  std::vector<int> offsets, triangles;
  Incidence(Eigen::Index n, const Triangles& tris) : offsets(static_cast<size_t>(n) + 1, 0) {
    for (Eigen::Index f = 0; f < tris.rows(); ++f) {
      for (int k = 0; k < 3; ++k) ++offsets[static_cast<size_t>(tris(f, k)) + 1];
    }
    for (size_t v = 1; v < offsets.size(); ++v) offsets[v] += offsets[v - 1];
    triangles.resize(static_cast<size_t>(offsets.back()));
    std::vector<int> at(offsets.begin(), offsets.end() - 1);
    for (Eigen::Index f = 0; f < tris.rows(); ++f) {
      for (int k = 0; k < 3; ++k) {
        triangles[static_cast<size_t>(at[static_cast<size_t>(tris(f, k))]++)] = static_cast<int>(f);
      }
    }
  }
  // Vertex v's triangles, in the order of their indices: `for (int f : incidence.of(v))`.
  struct Range {
    const int *first, *last;
    const int* begin() const { return first; }
    const int* end() const { return last; }
  };
  Range of(Eigen::Index v) const {
    const int* base = triangles.data();
    return {base + offsets[static_cast<size_t>(v)], base + offsets[static_cast<size_t>(v) + 1]};
  }
};

// Triangle f's doubled area in `x` along the reference's normal: not above zero when folded.
double signed_area(const PointsRef& x, const Points& reference_normals, const Triangles& tris,
                   Eigen::Index f) {
  return reference_normals.row(f).dot(face_cross(x, tris, f));
}

// How many of vertex v's triangles are turned over against the reference's normals.
int folded_around(const Points& x, const Points& reference_normals, const Triangles& tris,
                  const Incidence& inc, Eigen::Index v) {
  int count = 0;
  for (int f : inc.of(v)) {
    if (!(signed_area(x, reference_normals, tris, f) > 0.0)) ++count;
  }
  return count;
}

// Vertex v's unit normal as vertex_normals (normals.h) makes it: the cross products of its
// triangles, each taken from the triangle's first corner, summed in the triangles' order.
Eigen::RowVector3d vertex_normal(const Points& x, const Triangles& tris, const Incidence& inc,
                                 Eigen::Index v) {
  Eigen::RowVector3d n = Eigen::RowVector3d::Zero();
  for (int f : inc.of(v)) n += face_cross(x, tris, f);
  const double len = n.norm();
  return len > 0.0 ? Eigen::RowVector3d(n / len) : n;
}

// The corners of folded triangles moved one at a time, up to `passes` passes, each move kept only
// when fewer of that vertex's triangles are folded after it. A corner goes to its ring's mean plus
// the reference's offset from its own ring's mean (one step toward the reference's Laplacian
// coordinates); with `onto_edges` it may instead go where the reference's triangle puts it over
// that triangle's other edge as the edge now lies (its shape at rest, laid on the surface there),
// which turns a sliver back by a move the size of the sliver, not of the motion around it.
void move_fold_corners(UnfoldResult& out, const PointsRef& reference, const Points& ref_normals,
                       const MeshTopology& topology, const Incidence& incidence, int passes,
                       bool onto_edges) {
  if (out.folded_after == 0) return;
  const Triangles& tris = topology.triangles();
  const auto& nb = topology.neighbour_indices();
  Mask seeds;
  folded_vertices(out.vertices, ref_normals, tris, seeds);
  Points normals = onto_edges ? Points(out.vertices.rows(), 3) : Points();
  for (int pass = 0; pass < passes && out.folded_after > 0; ++pass) {
    // The vertex normals at the pass's start, as vertex_normals gives them, but only where a
    // move onto an edge may read them: at the corners of the seeds' triangles.
    if (onto_edges) {
      for (Eigen::Index v = 0; v < seeds.size(); ++v) {
        if (!seeds[v]) continue;
        for (int f : incidence.of(v)) {
          for (int k = 0; k < 3; ++k) {
            normals.row(tris(f, k)) = vertex_normal(out.vertices, tris, incidence, tris(f, k));
          }
        }
      }
    }
    bool improved = false;
    for (Eigen::Index v = 0; v < seeds.size(); ++v) {
      if (!seeds[v] || topology.ring_end(v) == topology.ring_begin(v)) continue;
      int best = folded_around(out.vertices, ref_normals, tris, incidence, v);
      if (best == 0) continue;
      const Eigen::RowVector3d old = out.vertices.row(v);
      Eigen::RowVector3d chosen = old;
      auto consider = [&](const Eigen::RowVector3d& candidate) {
        out.vertices.row(v) = candidate;
        const int folded = folded_around(out.vertices, ref_normals, tris, incidence, v);
        if (folded < best) {
          best = folded;
          chosen = candidate;
        }
        out.vertices.row(v) = old;
      };
      Eigen::RowVector3d mean = Eigen::RowVector3d::Zero(), ref_mean = mean;
      for (int k = topology.ring_begin(v); k < topology.ring_end(v); ++k) {
        mean += out.vertices.row(nb[static_cast<size_t>(k)]);
        ref_mean += reference.row(nb[static_cast<size_t>(k)]);
      }
      const double size = topology.ring_end(v) - topology.ring_begin(v);
      consider(mean / size + reference.row(v) - ref_mean / size);
      if (onto_edges) {
        for (int f : incidence.of(v)) {
          if (signed_area(out.vertices, ref_normals, tris, f) > 0.0) continue;
          int k = 0;
          while (tris(f, k) != v) ++k;
          const Eigen::Index a = tris(f, (k + 1) % 3), b = tris(f, (k + 2) % 3);
          const Eigen::RowVector3d ra = reference.row(a), edge_ref = reference.row(b) - ra;
          const Eigen::RowVector3d edge = out.vertices.row(b) - out.vertices.row(a);
          const double rest_length = edge_ref.norm(), length = edge.norm();
          const double ref_normal_length = ref_normals.row(f).norm();
          if (!(rest_length > 1e-12 && length > 1e-12 && ref_normal_length > 1e-24)) continue;
          // The reference's frame on its edge, and the same frame on the edge now, its normal
          // the surface's there.
          const Eigen::RowVector3d e1 = edge_ref / rest_length;
          const Eigen::RowVector3d n1 = ref_normals.row(f) / ref_normal_length;
          const Eigen::RowVector3d e2 = n1.cross(e1);
          const Eigen::RowVector3d u1 = edge / length;
          Eigen::RowVector3d m1 = normals.row(a) + normals.row(b);
          m1 -= m1.dot(u1) * u1;
          if (!(m1.norm() > 1e-12)) continue;
          m1.normalize();
          const Eigen::RowVector3d u2 = m1.cross(u1);
          const Eigen::RowVector3d d = (reference.row(v) - ra) * (length / rest_length);
          const Eigen::RowVector3d candidate =
              out.vertices.row(a) + d.dot(e1) * u1 + d.dot(e2) * u2 + d.dot(n1) * m1;
          // A move no larger than the triangle: a corner is put back, not sent across the face.
          const double reach = std::max(
              {length, (out.vertices.row(a) - old).norm(), (out.vertices.row(b) - old).norm()});
          if ((candidate - old).norm() <= reach) consider(candidate);
        }
      }
      if (chosen != old) {
        out.vertices.row(v) = chosen;
        out.moved[v] = true;
        improved = true;
      }
    }
    out.folded_after = folded_vertices(out.vertices, ref_normals, tris, seeds);
    if (!improved) break;
  }
}

// open_folds (fold_repair.h) on `out`, against the reference's unit face normals. Only the
// triangles of vertices that moved are looked at again: the work follows the folds, not the mesh.
void hold_folds_open(UnfoldResult& out, const PointsRef& reference, const Points& ref_normals,
                     const Triangles& tris, const Incidence& incidence, int rounds) {
  if (out.folded_after == 0) return;
  // Held above zero, not at it, so that rounding and the next round's steps of its neighbours
  // do not turn it back.
  constexpr double kHeldArea = 0.1;
  const Eigen::Index n = out.vertices.rows();
  std::vector<char> held(static_cast<size_t>(tris.rows()), 0);
  std::vector<Eigen::Index> active;
  for (Eigen::Index f = 0; f < tris.rows(); ++f) {
    if (!(signed_area(out.vertices, ref_normals, tris, f) > 0.0)) {
      held[static_cast<size_t>(f)] = 1;
      active.push_back(f);
    }
  }
  Points step = Points::Zero(n, 3);
  Eigen::VectorXi count = Eigen::VectorXi::Zero(n);
  std::vector<Eigen::Index> touched;
  for (int round = 0; round < rounds; ++round) {
    touched.clear();
    for (Eigen::Index f : active) {
      const Eigen::Index ia = tris(f, 0), ib = tris(f, 1), ic = tris(f, 2);
      const Eigen::RowVector3d a = out.vertices.row(ia), b = out.vertices.row(ib),
                               c = out.vertices.row(ic);
      const Eigen::RowVector3d nf = ref_normals.row(f);
      const double target = kHeldArea * face_cross(reference, tris, f).norm();
      const double now = signed_area(out.vertices, ref_normals, tris, f);
      if (now >= target) continue;
      const Eigen::RowVector3d gb = (c - a).cross(nf), gc = nf.cross(b - a), ga = -(gb + gc);
      const double norm2 = ga.squaredNorm() + gb.squaredNorm() + gc.squaredNorm();
      if (!(norm2 > 0.0)) continue;  // degenerate at rest: no direction opens it
      const double s = (target - now) / norm2;
      const Eigen::Index corners[3] = {ia, ib, ic};
      const Eigen::RowVector3d grads[3] = {ga, gb, gc};
      for (int k = 0; k < 3; ++k) {
        if (count[corners[k]] == 0) touched.push_back(corners[k]);
        step.row(corners[k]) += s * grads[k];
        ++count[corners[k]];
      }
    }
    if (touched.empty()) break;
    for (Eigen::Index v : touched) {
      out.vertices.row(v) += step.row(v) / count[v];
      out.moved[v] = true;
      step.row(v).setZero();
      count[v] = 0;
    }
    bool folded = false;
    for (Eigen::Index v : touched) {
      for (int f : incidence.of(v)) {
        if (signed_area(out.vertices, ref_normals, tris, f) > 0.0) continue;
        folded = true;
        if (!held[static_cast<size_t>(f)]) {
          held[static_cast<size_t>(f)] = 1;
          active.push_back(f);
        }
      }
    }
    if (!folded) break;
  }
  Mask unused;
  out.folded_after = folded_vertices(out.vertices, ref_normals, tris, unused);
}

// The displacement from the reference made harmonic over the folds and `rings` rings around them,
// the rings growing (up to `max_rounds`) until no fold is left; each step kept only when it leaves
// fewer folds.
void smooth_over_folds(UnfoldResult& out, const PointsRef& reference, const MeshTopology& topology,
                       int max_rounds) {
  if (out.folded_after == 0) return;
  const Triangles& tris = topology.triangles();
  const Points ref_normals = face_normals(reference, tris);
  for (int rings = 1; rings <= max_rounds && out.folded_after > 0; ++rings) {
    Mask seeds;
    folded_vertices(out.vertices, ref_normals, tris, seeds);
    const Mask band = (rings_from_region(topology, seeds, rings).array() <= rings).matrix();
    Points x;
    try {
      const HarmonicExtension extension(topology, band);
      x = reference + extension.apply(out.vertices - reference);
    } catch (const InvalidInput&) {
      break;  // the band has taken a whole piece of the mesh: nothing to interpolate from
    }
    Mask unused;
    const Eigen::Index left = folded_vertices(x, ref_normals, tris, unused);
    if (left < out.folded_after) {
      out.vertices = x;
      out.moved = out.moved.array() || band.array();
      out.folded_after = left;
    }
  }
}

// Up to `passes` fresh passes of similarity copies (unfold_once) from `out`'s vertices, while they
// help.
void copy_over_folds(UnfoldResult& out, const PointsRef& reference, const MeshTopology& topology,
                     int max_rounds, int passes) {
  for (int pass = 0; pass < passes && out.folded_after > 0; ++pass) {
    const UnfoldResult again = unfold_once(out.vertices, reference, topology, max_rounds);
    if (again.folded_after >= out.folded_after) break;
    out.vertices = again.vertices;
    out.moved = out.moved.array() || again.moved.array();
    out.folded_after = again.folded_after;
  }
}

// The repair of a head in motion: with `least_first`, the corners of folded triangles moved first
// (move_fold_corners, onto their edges as well), then the harmonic displacement for the folds
// they leave; otherwise the harmonic displacement first. Then the copies for what is left, and
// the corners again.
UnfoldResult unfold_in_motion(const PointsRef& vertices, const PointsRef& reference,
                              const Points& ref_normals, const MeshTopology& topology,
                              int max_rounds, bool least_first) {
  const Triangles& tris = topology.triangles();
  UnfoldResult out = unrepaired(vertices, ref_normals, tris);
  if (out.folded_after == 0) return out;
  const Incidence incidence(vertices.rows(), tris);
  if (least_first) {
    move_fold_corners(out, reference, ref_normals, topology, incidence, 4 * max_rounds, true);
    hold_folds_open(out, reference, ref_normals, tris, incidence, kOpenFoldsRounds);
  }
  smooth_over_folds(out, reference, topology, max_rounds);
  copy_over_folds(out, reference, topology, max_rounds, 4);
  move_fold_corners(out, reference, ref_normals, topology, incidence, 4 * max_rounds, true);
  return out;
}

}  // namespace

UnfoldResult unfold(const PointsRef& vertices, const PointsRef& reference,
                    const MeshTopology& topology, int max_rounds, bool keep_motion) {
  check_unfold_input(vertices, reference, topology, max_rounds, "unfold", "max_rounds", 0);
  const Triangles& tris = topology.triangles();
  const Points ref_normals = face_normals(reference, tris);
  if (keep_motion) {
    // The least change first: most folds of a head in motion are slivers (a mouth corner's)
    // that a small crossing motion turned over, and their corners go back without touching the
    // motion around them, while a band made harmonic, and still more a copy of the reference,
    // takes some of the motion of the skin around the fold with it. Where that leaves more
    // folds than the harmonic band first would, the band wins: a fold left is worse.
    UnfoldResult least =
        unfold_in_motion(vertices, reference, ref_normals, topology, max_rounds, true);
    if (least.folded_after == 0) return least;
    UnfoldResult banded =
        unfold_in_motion(vertices, reference, ref_normals, topology, max_rounds, false);
    return banded.folded_after < least.folded_after ? banded : least;
  }
  // The rounds grow their regions from every fold seen so far; folds that are left when those
  // regions stop helping usually go in a fresh pass that starts from them alone.
  UnfoldResult out = unfold_once(vertices, reference, topology, max_rounds);
  copy_over_folds(out, reference, topology, max_rounds, 3);
  // A copy cannot help where the reference itself has slivers beside a hole (a mouth corner):
  // the copy's seam turns a neighbouring sliver over. There the displacement from the
  // reference is made harmonic over the folds and rings around them, which is smooth across
  // such a seam.
  if (out.folded_after == 0) return out;
  smooth_over_folds(out, reference, topology, max_rounds);
  // What is left is a sliver or two that any smooth change turns over: their corners are moved
  // one at a time.
  if (out.folded_after == 0) return out;
  move_fold_corners(out, reference, ref_normals, topology, Incidence(vertices.rows(), tris),
                    4 * max_rounds, false);
  return out;
}

UnfoldResult open_folds(const PointsRef& vertices, const PointsRef& reference,
                        const MeshTopology& topology, int rounds) {
  check_unfold_input(vertices, reference, topology, rounds, __func__, "rounds", 1);
  const Triangles& tris = topology.triangles();
  const Points ref_normals = face_normals(reference, tris);
  UnfoldResult out = unrepaired(vertices, ref_normals, tris);
  hold_folds_open(out, reference, ref_normals, tris, Incidence(vertices.rows(), tris), rounds);
  return out;
}

Points keep_unfolded_at_folds(const PointsRef& before, const PointsRef& after,
                              const PointsRef& reference, const MeshTopology& topology, int rings,
                              int rounds) {
  const std::string where = __func__;
  const Eigen::Index n = topology.num_vertices();
  if (before.rows() != n || after.rows() != n || reference.rows() != n) {
    throw InvalidInput(where + ": before, after and reference need " + std::to_string(n) +
                       " vertices each, got " + std::to_string(before.rows()) + ", " +
                       std::to_string(after.rows()) + " and " + std::to_string(reference.rows()));
  }
  detail::require_iterations(rings, where, "rings", 1);
  detail::require_iterations(rounds, where, "rounds", 1);
  const Triangles& tris = topology.triangles();
  const Points ref_normals = face_normals(reference, tris);
  auto unfolded = [&](const Points& x) {
    const Points fn = face_normals(x, tris);
    std::vector<bool> ok(static_cast<size_t>(tris.rows()));
    for (Eigen::Index f = 0; f < tris.rows(); ++f) {
      ok[static_cast<size_t>(f)] = ref_normals.row(f).dot(fn.row(f)) > 0.0;
    }
    return ok;
  };
  const std::vector<bool> ok_before = unfolded(before);
  // The faces folded now that were not before, or none.
  auto new_folds = [&](const Points& x) {
    const std::vector<bool> ok = unfolded(x);
    std::vector<Eigen::Index> faces;
    for (Eigen::Index f = 0; f < tris.rows(); ++f) {
      if (ok_before[static_cast<size_t>(f)] && !ok[static_cast<size_t>(f)]) faces.push_back(f);
    }
    return faces;
  };
  Eigen::VectorXd w;
  auto blend = [&] {
    return Points((w.asDiagonal() * before + (1.0 - w.array()).matrix().asDiagonal() * after));
  };
  Points x = after;
  Mask seed = Mask::Constant(n, false);
  for (int round = 1; round <= rounds; ++round) {
    const std::vector<Eigen::Index> folded = new_folds(x);
    if (folded.empty()) break;
    for (Eigen::Index f : folded) {
      for (int k = 0; k < 3; ++k) seed[tris(f, k)] = true;
    }
    // Weight 1 on the folds so far, falling linearly to 0 past `reach` rings.
    const int reach = rings * round;
    w = 1.0 - rings_from_region(topology, seed, reach).cast<double>().array() / (reach + 1.0);
    x = blend();
    // A triangle thinner than the blend's slope across it (an eyelid rim) can fold between
    // corners blended differently: it takes its corners' largest weight, all three alike.
    for (int pass = 0; pass < 4 * reach; ++pass) {
      const std::vector<Eigen::Index> bad = new_folds(x);
      if (bad.empty()) break;
      std::vector<double> top(bad.size());
      for (size_t i = 0; i < bad.size(); ++i) {
        top[i] = std::max({w[tris(bad[i], 0)], w[tris(bad[i], 1)], w[tris(bad[i], 2)]});
      }
      for (size_t i = 0; i < bad.size(); ++i) {
        for (int k = 0; k < 3; ++k) w[tris(bad[i], k)] = std::max(w[tris(bad[i], k)], top[i]);
      }
      x = blend();
    }
  }
  return x;
}

}  // namespace mimic
