#include "mimic/motion_vectors.h"

#include <Eigen/Dense>
#include <cmath>
#include <string>
#include <utility>

#include "mimic/errors.h"

namespace mimic {

namespace {

// The rows of `moving` and `fixed` that `region` flags, as two point sets.
std::pair<Points, Points> rows_in(const PointsRef& moving, const PointsRef& fixed,
                                  const Mask& region) {
  Points a(region.count(), 3), b(region.count(), 3);
  for (Eigen::Index i = 0, k = 0; i < moving.rows(); ++i) {
    if (!region[i]) continue;
    a.row(k) = moving.row(i);
    b.row(k++) = fixed.row(i);
  }
  return {a, b};
}

}  // namespace

SimilarityTransform align_on_region(const PointsRef& moving, const PointsRef& fixed,
                                    const Mask& region, bool allow_scale) {
  const std::string where = __func__;
  detail::require_same_rows(moving, fixed, where, "the two shapes");
  if (region.size() != moving.rows()) {
    throw InvalidInput(where + ": the region needs one flag per vertex");
  }
  const Eigen::Index n = region.count();
  if (n < 3) {
    throw InvalidInput(where + ": the region has " + std::to_string(n) +
                       " vertices; alignment needs at least 3");
  }
  const auto [a, b] = rows_in(moving, fixed, region);
  return procrustes(a, b, Eigen::VectorXd(), {allow_scale, false}).transform;
}

MotionVectors motion_vectors(const PointsRef& neutral, const PointsRef& expression,
                             const Mask& region, bool stabilise) {
  const std::string where = __func__;
  detail::require_same_rows(neutral, expression, where, "the neutral and the expression");
  detail::require_finite(neutral, where, "neutral");
  detail::require_finite(expression, where, "expression");
  MotionVectors mv;
  if (stabilise) {
    if (region.size() != neutral.rows() || region.count() < 3) {
      throw InvalidInput(where +
                         ": the stabilisation region needs one flag per vertex and at "
                         "least 3 vertices");
    }
    const auto [a, b] = rows_in(expression, neutral, region);
    RobustProcrustesOptions o;
    o.fit = {false, false};
    // Below this scale (the head's units) a difference counts as noise, not motion. It is taken
    // from the region's spread about its centroid, which does not change when the head turns
    // (an axis-aligned box would, and with it the weights and the motion).
    const double spread =
        std::sqrt((b.rowwise() - b.colwise().mean()).rowwise().squaredNorm().mean());
    o.min_scale = 3e-3 * spread;
    mv.stabilisation = robust_procrustes(a, b, Eigen::VectorXd(), o).transform;
  }
  mv.vectors = mv.stabilisation.apply(expression) - neutral;
  return mv;
}

}  // namespace mimic
