#include "mimic/landmark_constraints.h"

#include <string>

#include "mimic/errors.h"

namespace mimic {

void LandmarkConstraints::validate(Eigen::Index num_vertices, const std::string& where) const {
  const Eigen::Index nl = corners.rows();
  if (weights.rows() != nl || targets.rows() != nl || (nl > 0 && corners.cols() != 3)) {
    throw InvalidInput(where + ": landmark corners, weights and targets must have the same rows");
  }
  if (nl > 0 && (corners.minCoeff() < 0 || corners.maxCoeff() >= num_vertices)) {
    throw InvalidInput(where + ": a landmark refers to a vertex outside the template");
  }
  detail::require_finite(weights, where, "landmark weights");
  detail::require_finite(targets, where, "landmark targets");
}

}  // namespace mimic
