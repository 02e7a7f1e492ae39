#pragma once
/// @file rbf_warp.h
/// Radial basis function warp of space (thesis 3.1.3, eq. 3.2–3.4): displacements known at
/// centres are interpolated everywhere as
///     F(x) = Σ_i w_i φ(|x − c_i| / ℓ) + a_0 + A x,
/// one (N+4)² system with one right-hand side per axis. Fit once, then apply to any points.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "mimic/types.h"

namespace mimic {

enum class RbfKernel {
  Thesis,      ///< φ(r) = sqrt(log10(r² + 1)), eq. 3.2
  ThinPlate,   ///< φ(r) = r² log r
  Biharmonic,  ///< φ(r) = r, the biharmonic Green's function in 3-D
  Gaussian,    ///< φ(r) = exp(−r²)
};

/// "thesis", "thin_plate", "biharmonic" or "gaussian". @throws InvalidInput naming the choices
RbfKernel rbf_kernel_from_name(const std::string& name);
std::string rbf_kernel_name(RbfKernel kernel);
std::vector<std::string> rbf_kernel_names();

/// φ(r / length_scale) for one distance r ≥ 0.
double rbf_kernel_value(RbfKernel kernel, double r, double length_scale);

/// The sign with which regularisation enters the kernel matrix. The thesis kernel and r are
/// conditionally negative definite (on weights that sum to zero the kernel matrix is negative
/// definite), so smoothing subtracts λ there; the thin-plate and Gaussian kernels add it. With the
/// wrong sign, λ can cancel an eigenvalue and make the system singular instead of smoother.
double regularization_sign(RbfKernel kernel);

struct RbfOptions {
  RbfKernel kernel = RbfKernel::Thesis;
  /// Distances are divided by this before φ; the thesis kernel depends on the units.
  double length_scale = 1.0;
  /// λ ≥ 0 on the kernel matrix diagonal (with regularization_sign()): 0 interpolates exactly,
  /// larger values smooth noisy centres, and λ → ∞ tends to the least-squares affine fit.
  /// In units of φ.
  double regularization = 0.0;
  /// true: the polynomial part is affine (eq. 3.3). false: a constant only, so that the warp
  /// does not grow linearly away from the centres (a face's proportions are not extrapolated
  /// down the neck or over the crown).
  bool affine = true;
};

class RbfWarp {
 public:
  /// Solves for the weights.
  /// @param[in] centres        #N by 3 positions where the displacement is known
  /// @param[in] displacements  #N by 3 displacements at the centres
  /// @pre #N ≥ 4 (1 without the affine part), centres distinct and, with the affine part, not
  ///      all in one plane; everything finite
  /// @throws InvalidInput for bad shapes, NaN, duplicate or coplanar centres, bad options
  /// @throws SolverError when the system is singular to working precision
  RbfWarp(const PointsRef& centres, const PointsRef& displacements, const RbfOptions& options = {});

  /// F(x) for each point, in parallel. @param[in] points #P by 3 @return #P by 3
  Points displacement(const PointsRef& points) const;
  /// x + F(x) for each point. @param[in] points #P by 3 @return #P by 3
  Points apply(const PointsRef& points) const;

  const Points& centres() const { return centres_; }
  const RbfOptions& options() const { return options_; }
  /// #N by 3 kernel weights w_i.
  const Eigen::Matrix<double, Eigen::Dynamic, 3>& weights() const { return weights_; }
  /// 4 by 3: the constant row a_0, then the linear part A (rows x, y, z).
  const Eigen::Matrix<double, 4, 3>& affine() const { return affine_; }
  /// Reciprocal condition estimate of the solved system (LU), for diagnostics.
  double rcond() const { return rcond_; }

  /// #N by 3: for each centre, the error of predicting its displacement from a warp fitted to
  /// all the other centres (same kernel and options). A centre whose error stands out is
  /// inconsistent with its neighbours, such as a mis-picked landmark. Computed from the one
  /// factorisation with Rippa's rule e_i = c_i / (G⁻¹)_ii, without refitting N times.
  Eigen::Matrix<double, Eigen::Dynamic, 3> leave_one_out_errors() const;

 private:
  Points centres_;
  RbfOptions options_;
  Eigen::Matrix<double, Eigen::Dynamic, 3> weights_;
  Eigen::Matrix<double, 4, 3> affine_;
  double rcond_ = 0.0;
  Eigen::MatrixXd inverse_diagonal_;  // diag(G⁻¹) for the kernel rows
};

}  // namespace mimic
