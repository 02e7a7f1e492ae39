#include "mimic/match_rejection.h"

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "median.h"
#include "mimic/errors.h"

namespace mimic {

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
