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
#include <utility>
#include <vector>

#include "mimic/landmark_constraints.h"
#include "mimic/match_rejection.h"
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

/// A linear shape model and what a fit may do with each component.
struct ShapeModel {
  ShapeModel(const PointsRef& base, const ShapeBasisRef& basis, Eigen::VectorXd column_scale,
             Eigen::VectorXd prior, Eigen::VectorXd lower, Eigen::VectorXd upper)
      : base(base),
        basis(basis),
        column_scale(std::move(column_scale)),
        prior(std::move(prior)),
        lower(std::move(lower)),
        upper(std::move(upper)) {}

  PointsRef base;                ///< #V by 3
  ShapeBasisRef basis;           ///< 3#V by K
  Eigen::VectorXd column_scale;  ///< K: each component's offsets are scaled by this
  Eigen::VectorXd prior;         ///< K: the weight of c_k² (identity: a Gaussian prior)
  Eigen::VectorXd lower, upper;  ///< K each; lower = upper holds a coefficient
};

/// The fit of one shape model to scans: the problem is checked and set up once (the landmarks'
/// rows of the basis, the centre the pose turns about), and fit() then runs its Gauss-Newton
/// steps, each of them match, trim, linearise, solve and move. The model's arrays are referred
/// to, not copied: they must outlive the object.
class ShapeModelFit {
 public:
  /// @param[in] triangles  the model's #F by 3 triangles
  /// @param[in] fitted     #V flags: the vertices that take data from the scan
  /// @throws InvalidInput for mismatched sizes, NaN, crossed bounds or an empty fitted region
  ShapeModelFit(const ShapeModel& model, const TrianglesRef& triangles, const Mask& fitted,
                const LandmarkConstraints& landmarks, const ShapeModelFitOptions& options);

  /// Steps until one moves no fitted vertex by more than the tolerance, or the iterations run
  /// out.
  /// @throws InvalidInput when a step finds too few matches on the scan
  ShapeModelFitResult fit(const TriangleBvh& scan) const;

 private:
  struct State;
  struct Matches {
    std::vector<Eigen::Index> vertex;  // the fitted vertices matched
    std::vector<double> residual;      // the plane distance of each to its match
    Points normals;                    // the scan's normal at each vertex's match (all rows)
  };

  Matches match(const TriangleBvh& scan, State& state) const;
  void trim(Matches& matches) const;
  void linearise(const Matches& matches, const State& state, Eigen::MatrixXd& a, Eigen::VectorXd& b,
                 double& landmark_sq) const;
  Eigen::VectorXd solve(const Eigen::MatrixXd& a, const Eigen::VectorXd& b,
                        const State& state) const;
  double move(const Eigen::VectorXd& delta, State& state) const;

  ShapeModel model_;
  Triangles triangles_;
  Mask fitted_;
  LandmarkConstraints landmarks_;
  ShapeModelFitOptions options_;
  Eigen::MatrixXd landmark_basis_;  // 3#L by K, column-scaled
  Points landmark_base_;            // #L by 3
  Eigen::RowVector3d centre_;       // of the fitted vertices of the base
  Eigen::VectorXd lo_, hi_;         // bounds of the unknowns (K coefficients, then 7 of pose)
};

}  // namespace mimic
