#pragma once
/// @file deformation_transfer.h
/// Deformation transfer (Sumner & Popovic 2004) in its gradient-domain form: one Poisson system
/// per target, factorised once and reused for every expression.

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <memory>

#include "mimic/types.h"

namespace mimic {

/// Deformation transfer onto one target neutral. The deformation of each source triangle (its
/// 3 by 3 deformation gradient, Sumner & Popović) is applied to the matching target triangle,
/// and the target vertices that best agree with all of them are solved for:
///     min Σ_t area_t |∇_t x − S_t ∇_t x_target|²  +  w Σ_anchors |x_a − x_target,a|²
///         + μ Σ_v area_v |x_v − (x_target,v + m_v)|²,
/// a Poisson system L x = b whose matrix (the target's cotangent Laplacian, the anchors and the
/// motion term) depends on the target alone. It is factorised once, here; each expression is
/// then a right-hand side and two triangular solves.
///
/// The last term (weight μ, off by default) holds each vertex weakly to the source's motion m
/// (source expression − source neutral, as given in the target's orientation): gradients fix
/// the motion's shape but not its place, and integrated from anchors far away (the forehead and
/// the ears for a mouth) small errors in them add up to a drift that a weak pull removes.
class DeformationTransfer {
 public:
  /// @param[in] target_neutral  #V by 3
  /// @param[in] triangles       #F by 3
  /// @param[in] anchors         #V flags of vertices held near the target (the rigid regions),
  ///                            at least one
  /// @param[in] anchor_weight   w, relative to the mean diagonal of the Laplacian
  /// @param[in] motion_weight   μ, the same way (0: gradients and anchors alone)
  DeformationTransfer(const PointsRef& target_neutral, const TrianglesRef& triangles,
                      const Mask& anchors, double anchor_weight = 1.0, double motion_weight = 0.0);
  ~DeformationTransfer();
  DeformationTransfer(const DeformationTransfer&) = delete;
  DeformationTransfer& operator=(const DeformationTransfer&) = delete;

  /// The target with the source's expression. The source shapes must be in the target's
  /// orientation (see align_on_region). intensity scales each deformation gradient's departure
  /// from the identity: 0 gives the target neutral, 1 the expression, above 1 exaggerates it.
  /// @param[in] source_neutral, source_expression  #V by 3
  Points transfer(const PointsRef& source_neutral, const PointsRef& source_expression,
                  double intensity = 1.0) const;

  const Points& target() const { return target_; }

 private:
  struct Factor;
  Points target_;
  Triangles triangles_;
  Mask anchors_;
  double anchor_weight_ = 0.0;            // w times the Laplacian's mean diagonal
  Eigen::SparseMatrix<double> gradient_;  // 3F by V
  Eigen::VectorXd gradient_weights_;      // 3F: each triangle's area on its 3 gradient rows
  Eigen::MatrixXd target_gradients_;      // 3F by 3: ∇ of the target's x, y, z per triangle
  Eigen::VectorXd motion_weights_;        // V: the motion term's weight per vertex
  std::unique_ptr<Factor> factor_;
};

}  // namespace mimic
