#pragma once
/// @file shape_model_fit.h
/// A linear shape model (a morphable model: identity modes and expression shapes as offsets)
/// fitted to a scan and landmarks by Gauss-Newton.
///
/// The shape is s(c) = base + Σ_k column_scale_k · c_k · basis_k, placed by a pose correction
/// x = σ R (s − centre) + centre + t about the centroid of the fitted vertices. Each step re-finds
/// the fitted vertices' closest points on the scan, rejects bad matches, trims outlying ones, and
/// solves for the coefficients and the pose (turn ω, move, scale change) that minimise
///     Σ_matches (n_i · (x_i − q_i))²  +  w Σ_landmarks |l_j − p_j|²  +  Σ_k prior_k c_k²
/// subject to lower ≤ c ≤ upper: a small bound-constrained least-squares problem of K + 7
/// unknowns (see bounded_least_squares).

#include <Eigen/Core>
#include <vector>

#include "mimic/match_rejection.h"
#include "mimic/nonrigid_icp.h"
#include "mimic/triangle_bvh.h"
#include "mimic/types.h"

namespace mimic {

/// 3N by K offsets in float, row 3 i + d for axis d of vertex i, one column per component: a
/// C-contiguous (N, 3, K) float32 numpy array maps onto it without a copy.
using ShapeBasis = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ShapeBasisRef = Eigen::Ref<const ShapeBasis>;

struct ShapeModelFitOptions {
  int iterations = 8;
  /// per landmark coordinate, against one point-to-plane match
  double landmark_weight = 1.0;
  /// stop when no fitted vertex moved more than this in a step
  double tolerance = 0.01;
  /// matches whose plane distance is more than this many robust deviations (1.4826 MAD) from the
  /// median, and more than `trim_floor` from it, are left out of a step; 0 keeps all
  double trim_deviations = 5.0;
  double trim_floor = 0.5;
  /// the pose correction may change the scale (false: σ stays 1)
  bool fit_scale = true;
  RejectionOptions rejection{10.0, 60.0, true};
};

struct ShapeModelIteration {
  Eigen::Index matched = 0;   ///< matches used in the step
  double rms_plane = 0.0;     ///< their plane distance before the step
  double landmark_rms = 0.0;  ///< the landmarks' distance to their targets before the step
  double step = 0.0;          ///< the largest move of a fitted vertex in the step
};

struct ShapeModelFitResult {
  Points vertices;               ///< #V by 3, the fitted shape placed by the pose
  Eigen::VectorXd coefficients;  ///< K
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double scale = 1.0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< what the pose turns and scales about
  double orientation = 1.0;                          ///< −1 when the scan's triangles face inward
  std::vector<ShapeModelIteration> iterations;
};

/// @param[in] base          #V by 3
/// @param[in] basis         3#V by K
/// @param[in] column_scale, prior, lower, upper  K each; lower = upper holds a coefficient
/// @param[in] fitted        #V flags: the vertices that take data from the scan
/// @throws InvalidInput for mismatched sizes, NaN, crossed bounds, or too few matches
ShapeModelFitResult fit_shape_model(const PointsRef& base, const ShapeBasisRef& basis,
                                    const Eigen::VectorXd& column_scale,
                                    const Eigen::VectorXd& prior, const Eigen::VectorXd& lower,
                                    const Eigen::VectorXd& upper, const TrianglesRef& triangles,
                                    const Mask& fitted, const TriangleBvh& scan,
                                    const LandmarkConstraints& landmarks,
                                    const ShapeModelFitOptions& options);

/// argmin ½ xᵀHx − gᵀx subject to lower ≤ x ≤ upper (H symmetric positive definite; bounds may
/// be infinite, and lower = upper holds a variable), by an active set: variables that leave their
/// box are held at the bound, and a held one is let go when its gradient points back inside.
/// @throws InvalidInput for mismatched sizes or crossed bounds
Eigen::VectorXd bounded_least_squares(const Eigen::MatrixXd& h, const Eigen::VectorXd& g,
                                      const Eigen::VectorXd& lower, const Eigen::VectorXd& upper);

}  // namespace mimic
