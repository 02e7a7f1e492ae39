#include "mimic/procrustes.h"

#include <Eigen/Dense>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <string>

#include "median.h"
#include "mimic/errors.h"

namespace mimic {
namespace {

// Median of the norm of a 3-D standard normal vector: turns a median residual into a sigma.
constexpr double kChi3Median = 1.5381722544550522;

using detail::median;

// True when the weighted, centred points span less than a plane (all on one line or a point).
bool collinear(const PointsRef& p, const Eigen::VectorXd& w, const Eigen::RowVector3d& mean) {
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    const Eigen::RowVector3d d = p.row(i) - mean;
    scatter += w[i] * d.transpose() * d;
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(scatter);
  const Eigen::Vector3d s = svd.singularValues();
  return !(s[0] > 0.0) || s[1] <= 1e-12 * s[0];
}

}  // namespace

Points SimilarityTransform::apply(const PointsRef& points) const {
  Points out = (scale * (points * rotation.transpose())).rowwise() + translation.transpose();
  return out;
}

Eigen::Matrix4d SimilarityTransform::matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = scale * rotation;
  m.topRightCorner<3, 1>() = translation;
  return m;
}

SimilarityTransform SimilarityTransform::inverse() const {
  if (!(scale > 0.0)) {
    throw InvalidInput(std::string{__func__} + ": scale must be positive to invert");
  }
  SimilarityTransform inv;
  inv.scale = 1.0 / scale;
  inv.rotation = rotation.transpose();
  inv.translation = -inv.scale * (inv.rotation * translation);
  return inv;
}

ProcrustesResult procrustes(const PointsRef& source, const PointsRef& target,
                            const Eigen::VectorXd& weights, const ProcrustesOptions& options) {
  const std::string where = __func__;
  const Eigen::Index n = source.rows();
  if (target.rows() != n) {
    throw InvalidInput(where + ": source has " + std::to_string(n) + " points but target has " +
                       std::to_string(target.rows()));
  }
  detail::require_finite(source, where, "source");
  detail::require_finite(target, where, "target");
  Eigen::VectorXd w = weights.size() == 0 ? Eigen::VectorXd::Ones(n) : weights;
  if (w.size() != n) {
    throw InvalidInput(where + ": " + std::to_string(w.size()) + " weights for " +
                       std::to_string(n) + " point pairs");
  }
  if (!w.allFinite() || (w.array() < 0.0).any()) {
    throw InvalidInput(where + ": weights must be finite and non-negative");
  }
  const auto used = (w.array() > 0.0).count();
  if (used < 3) {
    throw InvalidInput(where + ": needs at least 3 point pairs with positive weight, got " +
                       std::to_string(used));
  }
  const double total = w.sum();
  const Eigen::RowVector3d mean_s = (w.transpose() * source) / total;
  const Eigen::RowVector3d mean_t = (w.transpose() * target) / total;
  if (collinear(source, w, mean_s)) {
    throw InvalidInput(where +
                       ": source points are collinear (or coincide); the rotation about "
                       "their line is undetermined");
  }
  if (collinear(target, w, mean_t)) {
    throw InvalidInput(where +
                       ": target points are collinear (or coincide); the rotation about "
                       "their line is undetermined");
  }

  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double var_s = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::RowVector3d ds = source.row(i) - mean_s;
    const Eigen::RowVector3d dt = target.row(i) - mean_t;
    cov += w[i] * dt.transpose() * ds;
    var_s += w[i] * ds.squaredNorm();
  }
  cov /= total;
  var_s /= total;

  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d sign = Eigen::Vector3d::Ones();
  const double det = svd.matrixU().determinant() * svd.matrixV().determinant();
  if (det < 0.0 && !options.allow_reflection) sign[2] = -1.0;

  ProcrustesResult result;
  SimilarityTransform& tf = result.transform;
  tf.rotation = svd.matrixU() * sign.asDiagonal() * svd.matrixV().transpose();
  tf.scale = options.allow_scale ? svd.singularValues().dot(sign) / var_s : 1.0;
  tf.translation = mean_t.transpose() - tf.scale * tf.rotation * mean_s.transpose();
  result.reflected = tf.rotation.determinant() < 0.0;

  const Points moved = tf.apply(source);
  result.residuals = (moved - target).rowwise().norm();
  result.rms = std::sqrt(w.dot(result.residuals.cwiseAbs2()) / total);
  return result;
}

RobustProcrustesResult robust_procrustes(const PointsRef& source, const PointsRef& target,
                                         const Eigen::VectorXd& weights,
                                         const RobustProcrustesOptions& options) {
  const std::string where = __func__;
  const Eigen::Index n = source.rows();
  const Eigen::VectorXd prior = weights.size() == 0 ? Eigen::VectorXd::Ones(n) : weights;
  if (!(options.tukey_c > 0.0) || !(options.outlier_sigmas > 0.0) || options.max_iterations < 1) {
    throw InvalidInput(where +
                       ": tukey_c and outlier_sigmas must be positive and "
                       "max_iterations at least 1");
  }
  detail::require_iterations(options.max_iterations, where, "max_iterations", 1);

  RobustProcrustesResult out;
  static_cast<ProcrustesResult&>(out) = procrustes(source, target, prior, options.fit);
  Eigen::VectorXd w = prior;
  double sigma = 0.0;
  for (int it = 1; it <= options.max_iterations; ++it) {
    out.iterations = it;
    // Robust scale from the pairs that still count: the median residual of the weighted set.
    std::vector<double> r;
    for (Eigen::Index i = 0; i < n; ++i) {
      if (prior[i] > 0.0) r.push_back(out.residuals[i]);
    }
    sigma = std::max(median(r) / kChi3Median, options.min_scale);
    const double c = options.tukey_c * sigma;
    Eigen::VectorXd next(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      const double u = out.residuals[i] / c;
      next[i] = u < 1.0 ? prior[i] * (1.0 - u * u) * (1.0 - u * u) : 0.0;
    }
    if ((next.array() > 0.0).count() < 3) break;  // keep the last fit that had enough support
    const double change = (next - w).cwiseAbs().maxCoeff();
    w = next;
    static_cast<ProcrustesResult&>(out) = procrustes(source, target, w, options.fit);
    if (change < 1e-6) break;
  }
  out.weights = w;
  // The scale of the inliers, so that one wild point does not hide a second.
  std::vector<double> inlier;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (w[i] > 0.0) inlier.push_back(out.residuals[i]);
  }
  out.robust_sigma = std::max(median(inlier) / kChi3Median, options.min_scale);
  const double limit =
      std::max(options.outlier_sigmas * out.robust_sigma, options.min_outlier_distance);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (prior[i] > 0.0 && out.residuals[i] > limit) out.outliers.push_back(static_cast<int>(i));
  }
  return out;
}

}  // namespace mimic
