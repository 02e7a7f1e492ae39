#include "mimic/nonrigid_icp.h"

#include <Eigen/CholmodSupport>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "mimic/errors.h"
#include "mimic/fold_repair.h"
#include "mimic/normals.h"
#include "mimic/projection.h"

namespace mimic {

namespace {

using Sparse = Eigen::SparseMatrix<double>;

void validate(const NonrigidIcpOptions& o, const std::string& where) {
  if (o.stiffness.empty() || o.iterations_per_stage < 1) {
    throw InvalidInput(where + ": needs at least one stiffness stage and one iteration");
  }
  detail::require_iterations(static_cast<long long>(o.stiffness.size()) * o.iterations_per_stage,
                             where, "stiffness stages times iterations_per_stage", 1,
                             detail::kMaxSolverIterations);
  for (double s : o.stiffness) {
    if (!(s >= 0.0) || !std::isfinite(s)) throw InvalidInput(where + ": stiffness must be >= 0");
  }
  if (!(o.landmark_weight >= 0.0) || !(o.proximity > 0.0) || !(o.point_to_plane >= 0.0) ||
      !(o.point_to_plane <= 1.0) || !(o.tension >= 0.0)) {
    throw InvalidInput(where +
                       ": needs landmark_weight >= 0, proximity > 0, tension >= 0 and "
                       "point_to_plane in [0, 1]");
  }
}

}  // namespace

// The state of one fit: the fixed parts of the normal equations and the current solution.
struct NonrigidIcp::Problem {
  const NonrigidIcp& icp;
  const TriangleBvh& scan;
  const NonrigidIcpOptions& o;
  Points reference;
  Sparse landmark_normal;  // CᵀC
  Points landmark_rhs;     // Cᵀ(p − C x_r)
  Points d;                // displacement from the reference
  Mask candidates;
  double orientation = 1.0;
  bool oriented = false;
  // Simplicial: a head's system is too sparse for the supernodal factorisation's dense
  // blocks to pay, least of all on the reference BLAS a Debian machine has by default.
  Eigen::CholmodSimplicialLLT<Sparse> llt{};
  bool analysed = false;
  Eigen::VectorXd weights{};  // the stage's data weights (1: takes data)
  double stage_beta = 0.0;
  Sparse membrane{};     // the (weighted) graph Laplacian of the tension term
  Sparse bending{};      // Lᵀ W L
  Points last_points{};  // the previous iteration's closest points (NaN: none)

  Points x() const { return reference + d; }

  // One ICP iteration at stiffness λ. The first iteration of a stage picks which vertices take
  // data and factorises the system; the later ones keep that set, so that the matrix is the same
  // and each is a pair of triangular solves. A vertex of the set whose new match is rejected is
  // held where it is.
  IcpIteration iterate(double lambda, bool first_of_stage) {
    const Eigen::Index n = d.rows();
    const Points xs = x();
    const Points normals = vertex_normals(xs, icp.topology_.triangles());
    // Only the candidates are matched; the last closest point bounds the new distance, which
    // makes a tight search radius.
    Eigen::VectorXd hints = Eigen::VectorXd::Constant(n, o.rejection.max_distance);
    for (Eigen::Index i = 0; i < n; ++i) {
      if (candidates[i] && std::isfinite(last_points(i, 0))) {
        hints[i] = (xs.row(i) - last_points.row(i)).norm();
      }
    }
    const SurfaceHits hits =
        closest_points_of(scan, xs, candidates, o.rejection.max_distance, hints);
    last_points = hits.points;
    if (!oriented) {
      orientation = scan_orientation(hits, normals, o.rejection.max_distance);
      oriented = true;
    }
    const MatchRejection rej = reject_matches(hits, normals, orientation, o.rejection, candidates);
    if (first_of_stage) {
      weights = rej.accepted.cast<double>();
      const double beta = o.landmark_weight * lambda;
      Sparse a = lambda * (bending + o.tension * membrane) + beta * landmark_normal;
      for (Eigen::Index i = 0; i < n; ++i) a.coeffRef(i, i) += weights[i] + o.proximity;
      if (!analysed) llt.analyzePattern(a);
      analysed = true;
      llt.factorize(a);
      if (llt.info() != Eigen::Success) {
        throw SolverError("NonrigidIcp::fit: the fitting system is not positive definite");
      }
      stage_beta = beta;
    }
    Eigen::MatrixXd rhs = stage_beta * landmark_rhs + o.proximity * d;
    double sq = 0.0;
    Eigen::Index used = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      if (weights[i] == 0.0) continue;
      Eigen::RowVector3d target = xs.row(i);
      if (rej.accepted[i]) {
        // The match moved onto the scan's tangent plane at x_i: free to slide along the surface.
        const Eigen::RowVector3d r = hits.points.row(i) - xs.row(i);
        const Eigen::RowVector3d nn = hits.normals.row(i);
        const Eigen::RowVector3d along = r.dot(nn) * nn;
        target += along + (1.0 - o.point_to_plane) * (r - along);
        sq += r.squaredNorm();
        ++used;
      }
      rhs.row(i) += weights[i] * (target - reference.row(i));
    }
    d = llt.solve(rhs);
    if (!d.allFinite()) throw SolverError("NonrigidIcp::fit: the solve diverged");
    return {lambda,
            rej.accepted.count(),
            rej.missing,
            rej.too_far,
            rej.normals_disagree,
            rej.on_boundary,
            std::sqrt(sq / std::max<double>(1.0, static_cast<double>(used))),
            first_of_stage ? 1 : 0};
  }
};

NonrigidIcp::NonrigidIcp(Eigen::Index num_vertices, const TrianglesRef& triangles)
    : topology_(num_vertices, triangles) {
  laplacian_ = topology_.graph_laplacian();
  bilaplacian_ = laplacian_.transpose() * laplacian_;
}

NonrigidIcpResult NonrigidIcp::fit(const PointsRef& initial, const PointsRef& reference,
                                   const TriangleBvh& scan, const LandmarkConstraints& landmarks,
                                   const Mask& candidates, const NonrigidIcpOptions& o) const {
  const std::string where = "NonrigidIcp::fit";
  const Eigen::Index n = topology_.num_vertices();
  if (initial.rows() != n) {
    throw InvalidInput(where + ": " + std::to_string(initial.rows()) +
                       " vertices for a template of " + std::to_string(n));
  }
  detail::require_finite(initial, where, "initial");
  if (reference.rows() != 0 && reference.rows() != n) {
    throw InvalidInput(where + ": the reference shape must have one row per vertex, or none");
  }
  if (candidates.size() != 0 && candidates.size() != n) {
    throw InvalidInput(where + ": candidates must have one flag per vertex");
  }
  landmarks.validate(n, where);
  validate(o, where);

  Problem p{*this,
            scan,
            o,
            reference.rows() == 0 ? Points(initial) : Points(reference),
            Sparse(n, n),
            Points::Zero(n, 3),
            Points(),
            candidates};
  detail::require_finite(p.reference, where, "reference");
  if (p.candidates.size() == 0) p.candidates = Mask::Constant(n, true);
  p.last_points = Points::Constant(n, 3, std::numeric_limits<double>::quiet_NaN());
  std::vector<Eigen::Triplet<double>> ct;
  const Eigen::Index nl = landmarks.corners.rows();
  for (Eigen::Index l = 0; l < nl; ++l) {
    Eigen::RowVector3d cx = Eigen::RowVector3d::Zero();
    for (int a = 0; a < 3; ++a) {
      cx += landmarks.weights(l, a) * p.reference.row(landmarks.corners(l, a));
      for (int b = 0; b < 3; ++b) {
        ct.emplace_back(landmarks.corners(l, a), landmarks.corners(l, b),
                        landmarks.weights(l, a) * landmarks.weights(l, b));
      }
    }
    const Eigen::RowVector3d residual = landmarks.targets.row(l) - cx;
    for (int a = 0; a < 3; ++a) {
      p.landmark_rhs.row(landmarks.corners(l, a)) += landmarks.weights(l, a) * residual;
    }
  }
  p.landmark_normal.setFromTriplets(ct.begin(), ct.end());
  p.d = initial - p.reference;
  if (o.bending_weights.size() == 0) {
    p.bending = bilaplacian_;
  } else {
    if (o.bending_weights.size() != n || !(o.bending_weights.array() >= 0.0).all()) {
      throw InvalidInput(where + ": bending_weights needs one non-negative value per vertex");
    }
    p.bending = laplacian_.transpose() * o.bending_weights.asDiagonal() * laplacian_;
  }
  if (o.tension_weights.size() == 0) {
    p.membrane = laplacian_;
  } else {
    if (o.tension_weights.size() != n || !(o.tension_weights.array() >= 0.0).all()) {
      throw InvalidInput(where + ": tension_weights needs one non-negative value per vertex");
    }
    std::vector<Eigen::Triplet<double>> t;
    const auto& nb = topology_.neighbour_indices();
    for (Eigen::Index v = 0; v < n; ++v) {
      for (int k = topology_.ring_begin(v); k < topology_.ring_end(v); ++k) {
        const int u = nb[static_cast<size_t>(k)];
        const double w = 0.5 * (o.tension_weights[v] + o.tension_weights[u]);
        t.emplace_back(static_cast<int>(v), u, -w);
        t.emplace_back(static_cast<int>(v), static_cast<int>(v), w);
      }
    }
    p.membrane.resize(n, n);
    p.membrane.setFromTriplets(t.begin(), t.end());
  }

  NonrigidIcpResult result;
  for (double lambda : o.stiffness) {
    for (int it = 0; it < o.iterations_per_stage; ++it) {
      result.iterations.push_back(p.iterate(lambda, it == 0));
    }
  }
  const Points xs = p.x();
  const Triangles& tris = topology_.triangles();
  result.folded = count_flipped_triangles(p.reference, xs, tris);
  const Points normals = vertex_normals(xs, tris);
  const SurfaceHits hits = scan.closest_points(xs, o.rejection.max_distance);
  result.matched = reject_matches(hits, normals, p.orientation, o.rejection, p.candidates).accepted;
  result.vertices = xs;
  result.distance = hits.distance;
  result.orientation = p.orientation;
  return result;
}

}  // namespace mimic
