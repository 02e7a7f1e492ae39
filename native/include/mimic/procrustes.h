#pragma once
/// @file procrustes.h
/// Similarity registration of paired points (Umeyama 1991), plain, weighted and robust.
/// Thesis 3.1.2: the scan's landmarks are mapped onto the template's, v_r = s R v + t.

#include <Eigen/Core>
#include <vector>

#include "mimic/types.h"

namespace mimic {

/// x ↦ scale · rotation · x + translation. `rotation` is orthogonal; its determinant is -1 only
/// when a reflection was asked for and fits better.
struct SimilarityTransform {
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  /// @param[in] points  #P by 3
  /// @return #P by 3 transformed points
  Points apply(const PointsRef& points) const;
  /// The 4 by 4 homogeneous matrix.
  Eigen::Matrix4d matrix() const;
  /// The transform that undoes this one. @pre scale > 0
  SimilarityTransform inverse() const;
};

struct ProcrustesOptions {
  bool allow_scale = true;        ///< false: a rigid fit (scale fixed at 1)
  bool allow_reflection = false;  ///< true: det(rotation) may be -1
};

struct ProcrustesResult {
  SimilarityTransform transform;  ///< maps source onto target
  Eigen::VectorXd residuals;      ///< #P distances |T(source_i) − target_i|, in target units
  double rms = 0.0;               ///< weighted root mean square of the residuals
  bool reflected = false;         ///< det(rotation) < 0
};

/// Finds the similarity T minimising Σ w_i |T(source_i) − target_i|².
///
/// @param[in] source   #P by 3 points to be moved
/// @param[in] target   #P by 3 points they should land on
/// @param[in] weights  #P non-negative weights, or empty for all ones
/// @param[in] options  scale and reflection
/// @pre #P ≥ 3 pairs with positive weight, not collinear, all finite
/// @throws InvalidInput for mismatched counts, fewer than 3 weighted pairs, NaN, negative
///         weights, or collinear points
ProcrustesResult procrustes(const PointsRef& source, const PointsRef& target,
                            const Eigen::VectorXd& weights = Eigen::VectorXd(),
                            const ProcrustesOptions& options = {});

struct RobustProcrustesOptions {
  ProcrustesOptions fit;
  /// Tukey biweight cut-off, in robust standard deviations of the residuals.
  double tukey_c = 4.685;
  /// A pair is an outlier when its residual exceeds both outlier_sigmas robust standard
  /// deviations and min_outlier_distance (target units).
  double outlier_sigmas = 4.0;
  double min_outlier_distance = 0.0;
  /// Lower bound on the robust scale, in target units, so that exact data is not over-trimmed.
  double min_scale = 1e-9;
  int max_iterations = 30;
};

struct RobustProcrustesResult : ProcrustesResult {
  Eigen::VectorXd weights;    ///< #P final weights in [0, 1] (times the caller's weights)
  std::vector<int> outliers;  ///< indices of pairs judged mis-placed, in increasing order
  double robust_sigma = 0.0;  ///< robust standard deviation of the inlier residuals
  int iterations = 0;
};

/// Iteratively reweighted Procrustes with Tukey's biweight: a mis-picked landmark gets weight 0
/// and is named in `outliers` instead of pulling the fit.
///
/// @param[in] source   #P by 3
/// @param[in] target   #P by 3
/// @param[in] weights  #P prior weights, or empty for all ones
/// @pre as procrustes(), and at least 3 pairs must survive the trimming
RobustProcrustesResult robust_procrustes(const PointsRef& source, const PointsRef& target,
                                         const Eigen::VectorXd& weights = Eigen::VectorXd(),
                                         const RobustProcrustesOptions& options = {});

}  // namespace mimic
