#include "mimic/projection.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "median.h"
#include "mimic/errors.h"

namespace mimic {

SurfaceHits cylindrical_projection(const TriangleBvh& scan, const PointsRef& vertices,
                                   const Eigen::Vector3d& axis_point,
                                   const Eigen::Vector3d& axis_direction, double max_distance) {
  const std::string where = __func__;
  detail::require_coordinates(vertices, where, "vertices");
  detail::require_coordinates(axis_point.transpose(), where, "axis_point");
  detail::require_finite(axis_direction, where, "axis_direction");
  const double big = axis_direction.cwiseAbs().maxCoeff();
  if (!(big > 0.0)) throw InvalidInput(where + ": the axis direction is zero");
  const Eigen::RowVector3d a = (axis_direction / big).normalized().transpose();
  const Eigen::RowVector3d c = axis_point.transpose();
  Points dirs(vertices.rows(), 3);
  for (Eigen::Index i = 0; i < vertices.rows(); ++i) {
    const Eigen::RowVector3d r = vertices.row(i) - c;
    dirs.row(i) = r - r.dot(a) * a;  // perpendicular to the axis, away from it
  }
  return scan.ray_cast(vertices, dirs, true, max_distance);
}

SurfaceHits normal_projection(const TriangleBvh& scan, const PointsRef& vertices,
                              const PointsRef& normals, double max_distance) {
  if (normals.rows() != vertices.rows()) {
    throw InvalidInput(std::string{__func__} + ": " + std::to_string(normals.rows()) +
                       " normals for " + std::to_string(vertices.rows()) + " vertices");
  }
  return scan.ray_cast(vertices, normals, true, max_distance);
}

SurfaceHits closest_points_of(const TriangleBvh& scan, const PointsRef& vertices, const Mask& which,
                              double max_distance, const Eigen::VectorXd& radius_hints) {
  const std::string where = __func__;
  const Eigen::Index n = vertices.rows();
  if ((which.size() != 0 && which.size() != n) ||
      (radius_hints.size() != 0 && radius_hints.size() != n)) {
    throw InvalidInput(where + ": the flags and the radius hints need one entry per vertex (" +
                       std::to_string(n) + "), or none");
  }
  if (which.size() == 0 || which.all()) {
    return scan.closest_points(vertices, max_distance, radius_hints);
  }
  std::vector<Eigen::Index> ask;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (which[i]) ask.push_back(i);
  }
  const auto m = static_cast<Eigen::Index>(ask.size());
  Points q(m, 3);
  Eigen::VectorXd hints(radius_hints.size() == 0 ? 0 : m);
  for (Eigen::Index k = 0; k < m; ++k) {
    q.row(k) = vertices.row(ask[static_cast<size_t>(k)]);
    if (hints.size() != 0) hints[k] = radius_hints[ask[static_cast<size_t>(k)]];
  }
  const SurfaceHits found = scan.closest_points(q, max_distance, hints);
  SurfaceHits hits = SurfaceHits::none(n);
  for (Eigen::Index k = 0; k < m; ++k) hits.set_row(ask[static_cast<size_t>(k)], found, k);
  return hits;
}

double scan_orientation(const SurfaceHits& hits, const PointsRef& vertex_normals,
                        double max_distance) {
  std::vector<double> dots;
  for (Eigen::Index i = 0; i < hits.triangle.size(); ++i) {
    if (hits.triangle[i] >= 0 && hits.distance[i] <= max_distance) {
      dots.push_back(hits.normals.row(i).dot(vertex_normals.row(i)));
    }
  }
  if (dots.empty()) return 1.0;
  return detail::median(std::move(dots)) < 0.0 ? -1.0 : 1.0;
}

MatchRejection reject_matches(const SurfaceHits& hits, const PointsRef& vertex_normals,
                              double orientation, const RejectionOptions& options,
                              const Mask& candidates) {
  const std::string where = __func__;
  const Eigen::Index n = hits.triangle.size();
  if (vertex_normals.rows() != n || (candidates.size() != 0 && candidates.size() != n)) {
    throw InvalidInput(where + ": hits, normals and candidates must have one row per vertex");
  }
  const double cos_max = std::cos(options.max_normal_angle_deg * 3.14159265358979323846 / 180.0);
  MatchRejection r;
  r.accepted = Mask::Constant(n, false);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (candidates.size() != 0 && !candidates[i]) continue;
    if (hits.triangle[i] < 0) {
      ++r.missing;
    } else if (hits.distance[i] > options.max_distance) {
      ++r.too_far;
    } else if (options.max_normal_angle_deg < 180.0 &&
               orientation * hits.normals.row(i).dot(vertex_normals.row(i)) < cos_max) {
      ++r.normals_disagree;
    } else if (options.reject_boundary && hits.on_boundary[i]) {
      ++r.on_boundary;
    } else {
      r.accepted[i] = true;
    }
  }
  return r;
}

}  // namespace mimic

namespace mimic {

namespace {

// Jacobi averaging of the displacement into the unmatched vertices, `passes` times: each takes
// the mean of its neighbours' displacements, the matched ones held. Only the unmatched vertices
// within `passes` rings of a match can change (the rest stay at zero). Each of those sums its
// held neighbours once, as that sum never changes, and keeps a list of its free ones.
void diffuse_into_unmatched(const MeshTopology& topology, const Mask& matched, int passes,
                            Points& delta) {
  if (passes == 0) return;
  const Eigen::Index n = delta.rows();
  const Eigen::VectorXi rings = rings_from_region(topology, matched, passes);
  std::vector<int> slot(static_cast<size_t>(n), -1);
  std::vector<Eigen::Index> free;
  for (Eigen::Index v = 0; v < n; ++v) {
    if (!matched[v] && rings[v] <= passes && topology.ring_begin(v) != topology.ring_end(v)) {
      slot[static_cast<size_t>(v)] = static_cast<int>(free.size());
      free.push_back(v);
    }
  }
  if (free.empty()) return;
  const auto m = static_cast<Eigen::Index>(free.size());
  const auto& nb = topology.neighbour_indices();
  Points fixed = Points::Zero(m, 3);  // sum over matched neighbours
  Eigen::VectorXd inverse_degree(m);
  std::vector<int> begin(static_cast<size_t>(m) + 1, 0), links;
  for (Eigen::Index k = 0; k < m; ++k) {
    const Eigen::Index v = free[static_cast<size_t>(k)];
    const int b = topology.ring_begin(v), e = topology.ring_end(v);
    for (int j = b; j < e; ++j) {
      const int u = nb[static_cast<size_t>(j)];
      if (slot[static_cast<size_t>(u)] >= 0) {
        links.push_back(slot[static_cast<size_t>(u)]);
      } else {
        fixed.row(k) += delta.row(u);  // matched, or out of reach and zero
      }
    }
    begin[static_cast<size_t>(k) + 1] = static_cast<int>(links.size());
    inverse_degree[k] = 1.0 / static_cast<double>(e - b);
  }
  Points current = Points::Zero(m, 3), next(m, 3);
  for (int pass = 0; pass < passes; ++pass) {
#pragma omp parallel for schedule(static)
    for (Eigen::Index k = 0; k < m; ++k) {
      Eigen::RowVector3d sum = fixed.row(k);
      for (int j = begin[static_cast<size_t>(k)]; j < begin[static_cast<size_t>(k) + 1]; ++j) {
        sum += current.row(links[static_cast<size_t>(j)]);
      }
      next.row(k) = sum * inverse_degree[k];
    }
    current.swap(next);
  }
  for (Eigen::Index k = 0; k < m; ++k) delta.row(free[static_cast<size_t>(k)]) = current.row(k);
}

}  // namespace

SnapResult snap_to_surface(const PointsRef& vertices, const MeshTopology& topology,
                           const TriangleBvh& scan, double orientation,
                           const RejectionOptions& rejection, const Mask& candidates,
                           int diffusion_passes) {
  const std::string where = __func__;
  const Eigen::Index n = vertices.rows();
  if (topology.num_vertices() != n) {
    throw InvalidInput(where + ": " + std::to_string(n) + " vertices for a topology of " +
                       std::to_string(topology.num_vertices()));
  }
  detail::require_iterations(diffusion_passes, where, "diffusion_passes");
  if (candidates.size() != 0 && candidates.size() != n) {
    throw InvalidInput(where + ": " + std::to_string(candidates.size()) + " candidate flags for " +
                       std::to_string(n) + " vertices");
  }
  const Points normals = vertex_normals(vertices, topology.triangles());
  const SurfaceHits hits = closest_points_of(scan, vertices, candidates, rejection.max_distance);
  SnapResult out;
  out.rejection = reject_matches(hits, normals, orientation, rejection, candidates);
  out.matched = out.rejection.accepted;
  Points delta(n, 3);
#pragma omp parallel for schedule(static)
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!out.matched[i]) {
      delta.row(i).setZero();
      continue;
    }
    const Eigen::RowVector3d nn = hits.normals.row(i);
    delta.row(i) = (hits.points.row(i) - vertices.row(i)).dot(nn) * nn;
  }
  diffuse_into_unmatched(topology, out.matched, diffusion_passes, delta);
  out.vertices = vertices + delta;
  return out;
}

}  // namespace mimic
