#include "mimic/rbf_warp.h"

#include <Eigen/Dense>
#include <cmath>
#include <sstream>

#include "mimic/errors.h"
#include "mimic/kdtree.h"

namespace mimic {

namespace {

struct KernelName {
  RbfKernel kernel;
  const char* name;
};
constexpr KernelName kKernels[] = {{RbfKernel::Thesis, "thesis"},
                                   {RbfKernel::ThinPlate, "thin_plate"},
                                   {RbfKernel::Biharmonic, "biharmonic"},
                                   {RbfKernel::Gaussian, "gaussian"}};

}  // namespace

double regularization_sign(RbfKernel kernel) {
  switch (kernel) {
    case RbfKernel::Thesis:
    case RbfKernel::Biharmonic:
      return -1.0;
    case RbfKernel::ThinPlate:
    case RbfKernel::Gaussian:
      return 1.0;
  }
  return 1.0;
}

std::vector<std::string> rbf_kernel_names() {
  std::vector<std::string> names;
  for (const auto& k : kKernels) names.emplace_back(k.name);
  return names;
}

RbfKernel rbf_kernel_from_name(const std::string& name) {
  for (const auto& k : kKernels) {
    if (name == k.name) return k.kernel;
  }
  std::ostringstream msg;
  msg << __func__ << ": unknown kernel '" << name << "'; choose one of";
  for (const auto& k : kKernels) msg << ' ' << k.name;
  throw InvalidInput(msg.str());
}

std::string rbf_kernel_name(RbfKernel kernel) {
  for (const auto& k : kKernels) {
    if (k.kernel == kernel) return k.name;
  }
  return "unknown";
}

double rbf_kernel_value(RbfKernel kernel, double r, double length_scale) {
  const double s = r / length_scale;
  switch (kernel) {
    case RbfKernel::Thesis:
      return std::sqrt(std::log10(s * s + 1.0));
    case RbfKernel::ThinPlate:
      return s > 0.0 ? s * s * std::log(s) : 0.0;
    case RbfKernel::Biharmonic:
      return s;
    case RbfKernel::Gaussian:
      return std::exp(-s * s);
  }
  return 0.0;
}

RbfWarp::RbfWarp(const PointsRef& centres, const PointsRef& displacements,
                 const RbfOptions& options)
    : centres_(centres), options_(options) {
  const std::string where = "RbfWarp";
  const Eigen::Index n = centres_.rows();
  if (displacements.rows() != n) {
    throw InvalidInput(where + ": " + std::to_string(n) + " centres but " +
                       std::to_string(displacements.rows()) + " displacements");
  }
  const Eigen::Index terms = options_.affine ? 4 : 1;  // polynomial terms: 1, x, y, z or 1
  if (n < terms) {
    throw InvalidInput(where + ": needs at least " + std::to_string(terms) +
                       " centres for the polynomial part, got " + std::to_string(n));
  }
  detail::require_finite(centres_, where, "centres");
  detail::require_finite(displacements, where, "displacements");
  if (!(options_.length_scale > 0.0) || !std::isfinite(options_.length_scale)) {
    throw InvalidInput(where + ": length_scale must be positive and finite");
  }
  if (!(options_.regularization >= 0.0) || !std::isfinite(options_.regularization)) {
    throw InvalidInput(where + ": regularization must be non-negative and finite");
  }

  // Duplicate centres make two identical rows: name them rather than fail in the solver.
  const Eigen::RowVector3d lo = centres_.colwise().minCoeff();
  const Eigen::RowVector3d hi = centres_.colwise().maxCoeff();
  const double tolerance = 1e-9 * std::max((hi - lo).norm(), 1e-300);
  const KdTree tree(centres_);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (const auto& [j, d] : tree.radius(centres_.row(i).transpose(), tolerance)) {
      if (j > i) {
        throw InvalidInput(where + ": centres " + std::to_string(i) + " and " + std::to_string(j) +
                           " coincide");
      }
    }
  }
  // The affine part is determined only by centres that span 3-D.
  const Eigen::RowVector3d mean = centres_.colwise().mean();
  const Eigen::Matrix3d scatter =
      (centres_.rowwise() - mean).transpose() * (centres_.rowwise() - mean);
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(scatter).singularValues();
  if (options_.affine && sv[2] <= 1e-12 * sv[0]) {
    throw InvalidInput(where +
                       ": centres lie in one plane (or on a line); the affine part needs "
                       "at least 4 points that are not coplanar");
  }

  const Eigen::Index m = n + terms;
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(m, m);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = i; j < n; ++j) {
      const double phi = rbf_kernel_value(
          options_.kernel, (centres_.row(i) - centres_.row(j)).norm(), options_.length_scale);
      g(i, j) = phi;
      g(j, i) = phi;
    }
    g(i, i) += regularization_sign(options_.kernel) * options_.regularization;
    g(i, n) = 1.0;
    g(n, i) = 1.0;
    for (Eigen::Index d = 0; d + 1 < terms; ++d) {
      g(i, n + 1 + d) = centres_(i, d);
      g(n + 1 + d, i) = centres_(i, d);
    }
  }
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(m, 3);
  rhs.topRows(n) = displacements;

  // The system is symmetric but indefinite (the affine block is zero): LDLT is unreliable here.
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(g);
  rcond_ = lu.rcond();
  const Eigen::MatrixXd solution = lu.solve(rhs);
  const double scale = std::max(rhs.norm(), 1e-300);
  if (!solution.allFinite() || !(rcond_ > 1e-15) || (g * solution - rhs).norm() > 1e-6 * scale) {
    std::ostringstream msg;
    msg << where << ": the RBF system is singular (reciprocal condition " << rcond_
        << "); try another kernel, a different length_scale, or regularization > 0";
    throw SolverError(msg.str());
  }
  weights_ = solution.topRows(n);
  affine_.setZero();
  affine_.topRows(terms) = solution.bottomRows(terms);
  inverse_diagonal_ = lu.inverse().diagonal().head(n);
}

Eigen::Matrix<double, Eigen::Dynamic, 3> RbfWarp::leave_one_out_errors() const {
  return weights_.array().colwise() / inverse_diagonal_.col(0).array();
}

Points RbfWarp::displacement(const PointsRef& points) const {
  detail::require_finite(points, "RbfWarp::displacement", "points");
  const Eigen::Index p = points.rows();
  const Eigen::Index n = centres_.rows();
  Points out(p, 3);
#pragma omp parallel for schedule(static)
  for (Eigen::Index k = 0; k < p; ++k) {
    const Eigen::RowVector3d x = points.row(k);
    Eigen::RowVector3d f = affine_.row(0) + x * affine_.bottomRows(3);
    for (Eigen::Index i = 0; i < n; ++i) {
      f += rbf_kernel_value(options_.kernel, (x - centres_.row(i)).norm(), options_.length_scale) *
           weights_.row(i);
    }
    out.row(k) = f;
  }
  return out;
}

Points RbfWarp::apply(const PointsRef& points) const { return points + displacement(points); }

}  // namespace mimic
