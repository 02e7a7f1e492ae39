#include "mimic/deformation_transfer.h"

#include <Eigen/CholmodSupport>
#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

#include "mimic/errors.h"

namespace mimic {

namespace {

// Sumner & Popović's frame of a triangle: its two edges and a normal scaled to their size.
Eigen::Matrix3d triangle_frame(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                               const Eigen::Vector3d& c) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a, n = e1.cross(e2);
  const double len = std::sqrt(n.norm());
  Eigen::Matrix3d m;
  m.col(0) = e1;
  m.col(1) = e2;
  m.col(2) = len > 0.0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
  return m;
}

}  // namespace

struct DeformationTransfer::Factor {
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>> llt;
};

DeformationTransfer::DeformationTransfer(const PointsRef& target_neutral,
                                         const TrianglesRef& triangles, const Mask& anchors,
                                         double anchor_weight, double motion_weight)
    : target_(target_neutral),
      triangles_(triangles),
      anchors_(anchors),
      factor_(std::make_unique<Factor>()) {
  const std::string where = "DeformationTransfer";
  const Eigen::Index n = target_.rows(), nf = triangles_.rows();
  detail::require_finite(target_, where, "target neutral");
  if (nf == 0) throw InvalidInput(where + ": the mesh has no triangles");
  if (triangles_.minCoeff() < 0 || triangles_.maxCoeff() >= n) {
    throw InvalidInput(where + ": a triangle refers to a vertex outside [0, " + std::to_string(n) +
                       ")");
  }
  if (anchors_.size() != n || anchors_.count() == 0) {
    throw InvalidInput(where + ": needs one anchor flag per vertex, and at least one anchor");
  }
  if (!(anchor_weight > 0.0) || !std::isfinite(anchor_weight)) {
    throw InvalidInput(where + ": anchor_weight must be positive");
  }
  if (!(motion_weight >= 0.0) || !std::isfinite(motion_weight)) {
    throw InvalidInput(where + ": motion_weight must be non-negative");
  }
  // The gradient of a function linear on each triangle: 3 rows (x, y, z) per triangle.
  std::vector<Eigen::Triplet<double>> g;
  g.reserve(static_cast<size_t>(9 * nf));
  Eigen::VectorXd area(nf);
  for (Eigen::Index t = 0; t < nf; ++t) {
    const Eigen::Vector3d p[3] = {target_.row(triangles_(t, 0)).transpose(),
                                  target_.row(triangles_(t, 1)).transpose(),
                                  target_.row(triangles_(t, 2)).transpose()};
    const Eigen::Vector3d nrm = (p[1] - p[0]).cross(p[2] - p[0]);
    const double twice_area = nrm.norm();
    area[t] = 0.5 * twice_area;
    if (!(twice_area > 0.0)) continue;  // a degenerate triangle carries no gradient
    const Eigen::Vector3d u = nrm / twice_area;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d grad = u.cross(p[(k + 2) % 3] - p[(k + 1) % 3]) / twice_area;
      for (int d = 0; d < 3; ++d) {
        g.emplace_back(static_cast<int>(3 * t + d), triangles_(t, k), grad[d]);
      }
    }
  }
  gradient_.resize(3 * nf, n);
  gradient_.setFromTriplets(g.begin(), g.end());
  target_gradients_ = gradient_ * target_;
  gradient_weights_.resize(3 * nf);
  for (Eigen::Index t = 0; t < nf; ++t) gradient_weights_.segment<3>(3 * t).setConstant(area[t]);
  // L = Gᵀ A G: the cotangent Laplacian, positive semi-definite; the anchors make it definite.
  Eigen::SparseMatrix<double> l =
      gradient_.transpose() * gradient_weights_.asDiagonal() * gradient_;
  const double scale = area.mean() > 0.0 ? l.diagonal().mean() : 1.0;
  anchor_weight_ = anchor_weight * scale;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (anchors_[i]) l.coeffRef(i, i) += anchor_weight_;
  }
  // The motion term: each vertex's area (a third of its triangles'), relative to the mean.
  motion_weights_ = Eigen::VectorXd::Zero(n);
  if (motion_weight > 0.0) {
    for (Eigen::Index t = 0; t < nf; ++t) {
      for (int k = 0; k < 3; ++k) motion_weights_[triangles_(t, k)] += area[t] / 3.0;
    }
    const double mean = motion_weights_.mean();
    motion_weights_ *= mean > 0.0 ? motion_weight * scale / mean : 0.0;
    for (Eigen::Index i = 0; i < n; ++i) l.coeffRef(i, i) += motion_weights_[i];
  }
  factor_->llt.compute(l);
  if (factor_->llt.info() != Eigen::Success) {
    throw SolverError(where + ": the transfer system could not be factorised");
  }
}

DeformationTransfer::~DeformationTransfer() = default;

Points DeformationTransfer::transfer(const PointsRef& source_neutral,
                                     const PointsRef& source_expression, double intensity) const {
  const std::string where = "DeformationTransfer::transfer";
  detail::require_same_rows(target_, source_neutral, where, "the target and the source neutral");
  detail::require_same_rows(target_, source_expression, where,
                            "the target and the source expression");
  detail::require_finite(source_neutral, where, "source neutral");
  detail::require_finite(source_expression, where, "source expression");
  if (!std::isfinite(intensity)) throw InvalidInput(where + ": intensity must be finite");
  const Eigen::Index nf = triangles_.rows();
  // Desired gradients: each target triangle's gradients under its source triangle's
  // deformation, D_t = J_t S_tᵀ.
  Eigen::MatrixXd desired(3 * nf, 3);
#pragma omp parallel for schedule(static)
  for (Eigen::Index t = 0; t < nf; ++t) {
    const auto v = [&](const PointsRef& m, int k) {
      return Eigen::Vector3d(m.row(triangles_(t, k)).transpose());
    };
    const Eigen::Matrix3d vn =
        triangle_frame(v(source_neutral, 0), v(source_neutral, 1), v(source_neutral, 2));
    const Eigen::Matrix3d ve =
        triangle_frame(v(source_expression, 0), v(source_expression, 1), v(source_expression, 2));
    Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
    Eigen::FullPivLU<Eigen::Matrix3d> lu(vn);
    if (lu.isInvertible()) s = ve * lu.inverse();
    s = Eigen::Matrix3d::Identity() + intensity * (s - Eigen::Matrix3d::Identity());
    desired.middleRows<3>(3 * t) = target_gradients_.middleRows<3>(3 * t) * s.transpose();
  }
  Eigen::MatrixXd rhs = gradient_.transpose() * (gradient_weights_.asDiagonal() * desired);
  for (Eigen::Index i = 0; i < target_.rows(); ++i) {
    if (anchors_[i]) rhs.row(i) += anchor_weight_ * target_.row(i);
    if (motion_weights_[i] > 0.0) {
      rhs.row(i) +=
          motion_weights_[i] *
          (target_.row(i) + intensity * (source_expression.row(i) - source_neutral.row(i)));
    }
  }
  const Eigen::MatrixXd x = factor_->llt.solve(rhs);
  if (!x.allFinite()) throw SolverError(where + ": the solve failed");
  return x;
}

}  // namespace mimic
