#include "mimic/clone_thesis.h"

#include <cmath>
#include <string>

#include "mimic/errors.h"
#include "mimic/smoothing.h"

namespace mimic {

Points clone_thesis(const PointsRef& target_neutral, const PointsRef& motion,
                    const PointsRef& source, const MeshTopology& topology, double intensity,
                    double smoothing) {
  const std::string where = __func__;
  detail::require_same_rows(target_neutral, motion, where, "the target and the motion vectors");
  detail::require_same_rows(target_neutral, source, where, "the target and the source");
  detail::require_finite(motion, where, "motion vectors");
  if (!std::isfinite(intensity)) throw InvalidInput(where + ": intensity must be finite");
  const Eigen::RowVector3d t_size =
      target_neutral.colwise().maxCoeff() - target_neutral.colwise().minCoeff();
  const Eigen::RowVector3d s_size = source.colwise().maxCoeff() - source.colwise().minCoeff();
  if (!(s_size.array() > 0.0).all()) {
    throw InvalidInput(where + ": the source's bounding box is flat along an axis");
  }
  const Eigen::RowVector3d f = intensity * t_size.cwiseQuotient(s_size);  // eq. 3.10
  const Points moved = target_neutral + (motion.array().rowwise() * f.array()).matrix();
  return laplacian_smooth(moved, topology, smoothing, 1);  // eq. 3.12, once
}

}  // namespace mimic
