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

}  // namespace mimic
