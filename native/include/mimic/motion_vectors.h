#pragma once
/// @file motion_vectors.h
/// Motion vectors between a neutral and an expression on one mesh (thesis 3.2.1), taken after a
/// robust rigid stabilisation on the regions that do not move.

#include <Eigen/Core>

#include "mimic/procrustes.h"
#include "mimic/types.h"

namespace mimic {

/// The rigid transform (rotation and translation; with allow_scale a similarity) that best maps
/// `moving` onto `fixed` over the vertices of `region`.
/// @param[in] moving, fixed  #V by 3, the same mesh in two shapes
/// @param[in] region         #V flags, at least 3 non-collinear vertices set
SimilarityTransform align_on_region(const PointsRef& moving, const PointsRef& fixed,
                                    const Mask& region, bool allow_scale = false);

struct MotionVectors {
  Points vectors;                     ///< #V by 3, expression − neutral, in the neutral's frame
  SimilarityTransform stabilisation;  ///< applied to the expression first (identity if not)
};

/// Thesis eq. 3.8, MV = v_expression − v_neutral. With `stabilise`, the expression is first
/// moved rigidly onto the neutral over `region` (parts out of the mouth's and jaw's reach), so
/// that a change of head pose between the two scans is not taken for motion. The alignment is
/// robust (Tukey-reweighted): vertices of the region that do move (a squinting eye) lose their
/// weight, and what stays still sets the pose.
MotionVectors motion_vectors(const PointsRef& neutral, const PointsRef& expression,
                             const Mask& region, bool stabilise = true);

}  // namespace mimic
