#include "mimic/shape_model_fit.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "median.h"
#include "mimic/bounded_least_squares.h"
#include "mimic/errors.h"
#include "mimic/mesh_topology.h"
#include "mimic/normals.h"
#include "mimic/projection.h"

namespace mimic {

namespace {

constexpr Eigen::Index kMinMatches = 10;

using detail::median;

}  // namespace

// What changes from step to step: the coefficients and the pose in the result, and the shape.
struct ShapeModelFit::State {
  ShapeModelFitResult out;
  Points x;  // the shape placed by the pose
  bool oriented = false;
};

ShapeModelFit::ShapeModelFit(const ShapeModel& model, const TrianglesRef& triangles,
                             const Mask& fitted, const LandmarkConstraints& landmarks,
                             const ShapeModelFitOptions& o)
    : model_(model), triangles_(triangles), fitted_(fitted), landmarks_(landmarks), options_(o) {
  const std::string where = "fit_shape_model";
  const Eigen::Index n = model.base.rows(), k = model.basis.cols(), nl = landmarks.corners.rows();
  detail::require_size(model.basis.rows(), 3 * n, where, "the basis (3 rows a vertex)");
  detail::require_size(model.column_scale.size(), k, where, "column_scale");
  detail::require_size(model.prior.size(), k, where, "prior");
  detail::require_size(model.lower.size(), k, where, "lower");
  detail::require_size(model.upper.size(), k, where, "upper");
  detail::require_one_per_vertex(fitted, n, where, "fitted region");
  detail::require_finite(model.base, where, "base");
  detail::require_finite(model.basis, where, "basis");
  detail::require_finite(model.column_scale, where, "column_scale");
  detail::require_finite(model.prior, where, "prior");
  if (model.lower.hasNaN() || model.upper.hasNaN() ||
      (model.lower.array() > model.upper.array()).any()) {
    throw InvalidInput(where + ": every lower bound must be at most its upper bound");
  }
  detail::require_triangle_indices(triangles, n, where);
  landmarks.validate(n, where);
  detail::require_iterations(o.iterations, where, "iterations", 1, detail::kMaxSolverIterations);
  if (!(o.landmark_weight >= 0.0) || !(o.tolerance >= 0.0) || !(o.trim_deviations >= 0.0) ||
      !(o.trim_floor >= 0.0) || !std::isfinite(o.landmark_weight)) {
    throw InvalidInput(where +
                       ": needs landmark_weight, tolerance, trim_deviations and trim_floor >= 0");
  }
  if (fitted.count() == 0) throw InvalidInput(where + ": no vertex is in the fitted region");
  // Unknowns: the coefficients, then a turn, a move and a change of scale.
  const Eigen::Index u = k + 7;
  lo_.resize(u);
  hi_.resize(u);
  lo_ << model.lower, Eigen::VectorXd::Constant(7, -std::numeric_limits<double>::infinity());
  hi_ << model.upper, Eigen::VectorXd::Constant(7, std::numeric_limits<double>::infinity());
  if (!o.fit_scale) lo_[u - 1] = hi_[u - 1] = 0.0;

  // The landmarks' own basis: 3 rows of K per landmark.
  landmark_basis_ = Eigen::MatrixXd::Zero(3 * nl, k);
  landmark_base_ = Points::Zero(nl, 3);
  for (Eigen::Index l = 0; l < nl; ++l) {
    for (int c = 0; c < 3; ++c) {
      const int v = landmarks.corners(l, c);
      const double w = landmarks.weights(l, c);
      landmark_base_.row(l) += w * model.base.row(v);
      landmark_basis_.middleRows(3 * l, 3) += w * model.basis.middleRows(3 * v, 3).cast<double>();
    }
  }
  landmark_basis_ = landmark_basis_ * model.column_scale.asDiagonal();
  centre_ = Eigen::RowVector3d::Zero();
  for (Eigen::Index i = 0; i < n; ++i) {
    if (fitted[i]) centre_ += model.base.row(i);
  }
  centre_ /= static_cast<double>(fitted.count());
}

ShapeModelFitResult ShapeModelFit::fit(const TriangleBvh& scan) const {
  State state;
  state.out.coefficients = Eigen::VectorXd::Zero(model_.basis.cols());
  state.out.centre = centre_.transpose();
  state.x = model_.base;
  const Eigen::Index nl = landmarks_.corners.rows();
  for (int step = 0; step < options_.iterations; ++step) {
    Matches matches = match(scan, state);
    trim(matches);
    Eigen::MatrixXd a;
    Eigen::VectorXd b;
    double landmark_sq = 0.0;
    linearise(matches, state, a, b, landmark_sq);
    const double step_size = move(solve(a, b, state), state);
    const auto m = static_cast<Eigen::Index>(matches.vertex.size());
    double rr = 0.0;
    for (double v : matches.residual) rr += v * v;
    state.out.iterations.push_back({m, std::sqrt(rr / static_cast<double>(m)),
                                    nl > 0 ? std::sqrt(landmark_sq / static_cast<double>(nl)) : 0.0,
                                    step_size});
    if (step_size < options_.tolerance) break;
  }
  state.out.vertices = std::move(state.x);
  return std::move(state.out);
}

// The fitted vertices' closest points on the scan, the bad ones rejected (the scan's orientation
// is measured at the first step), as plane distances.
ShapeModelFit::Matches ShapeModelFit::match(const TriangleBvh& scan, State& state) const {
  const RejectionOptions& rejection = options_.rejection;
  const Points normals = vertex_normals(state.x, triangles_);
  const SurfaceHits hits = closest_points_of(scan, state.x, fitted_, rejection.max_distance);
  if (!state.oriented) {
    state.out.orientation = scan_orientation(hits, normals, rejection.max_distance);
    state.oriented = true;
  }
  const Mask accepted =
      reject_matches(hits, normals, state.out.orientation, rejection, fitted_).accepted;
  Matches matches;
  for (Eigen::Index i = 0; i < state.x.rows(); ++i) {
    if (!accepted[i]) continue;
    matches.vertex.push_back(i);
    matches.residual.push_back(hits.normals.row(i).dot(hits.points.row(i) - state.x.row(i)));
  }
  matches.normals = hits.normals;
  return matches;
}

// Outlying matches left out: a plane distance more than trim_deviations robust deviations from
// the median (and more than trim_floor). Only when there are more matches than the fewest a step
// may use, so that the median and its deviation mean something.
void ShapeModelFit::trim(Matches& matches) const {
  std::vector<Eigen::Index>& ok = matches.vertex;
  std::vector<double>& r = matches.residual;
  if (options_.trim_deviations > 0.0 && static_cast<Eigen::Index>(r.size()) > kMinMatches) {
    const double med = median(r);
    std::vector<double> dev(r.size());
    for (size_t j = 0; j < r.size(); ++j) dev[j] = std::abs(r[j] - med);
    const double keep =
        std::max(options_.trim_deviations * 1.4826 * median(dev), options_.trim_floor);
    size_t kept = 0;
    for (size_t j = 0; j < r.size(); ++j) {
      if (dev[j] > keep) continue;
      ok[kept] = ok[j];
      r[kept++] = r[j];
    }
    ok.resize(kept);
    r.resize(kept);
  }
  const auto m = static_cast<Eigen::Index>(ok.size());
  const Eigen::Index k = model_.basis.cols();
  // A quarter of the model's components, and never fewer than kMinMatches: too few points of the
  // surface to say anything about the shape.
  if (m < std::max<Eigen::Index>(k / 4, kMinMatches)) {
    throw InvalidInput("fit_shape_model: the model found only " + std::to_string(m) +
                       " matches on the scan (is the scan of a face, and are its landmarks "
                       "right?)");
  }
}

// The step's linear system, a row per match and three per landmark.
// x = σ R (s − centre) + centre + t turns and scales about pivot = centre + t: a step's rows are
// d(n·x)/dc = σ (Rᵀn)·basis, d/dω = (x − pivot) × n, d/dt = n, d/dσ = n·(x − pivot).
void ShapeModelFit::linearise(const Matches& matches, const State& state, Eigen::MatrixXd& a,
                              Eigen::VectorXd& b, double& landmark_sq) const {
  const Eigen::Index k = model_.basis.cols(), u = k + 7, nl = landmarks_.corners.rows();
  const auto m = static_cast<Eigen::Index>(matches.vertex.size());
  const ShapeModelFitResult& out = state.out;
  const Eigen::Matrix3d& rotation = out.rotation;
  const double sigma = out.scale;
  const Eigen::VectorXd& c = out.coefficients;
  const double sqrt_lw = std::sqrt(options_.landmark_weight);
  const Eigen::RowVector3d pivot = centre_ + out.translation.transpose();
  a.resize(m + 3 * nl, u);
  b.resize(m + 3 * nl);
#pragma omp parallel for schedule(static)
  for (Eigen::Index j = 0; j < m; ++j) {
    const Eigen::Index i = matches.vertex[static_cast<size_t>(j)];
    const Eigen::RowVector3d nrm = matches.normals.row(i), arm = state.x.row(i) - pivot;
    const Eigen::RowVector3f turned = (nrm * rotation).cast<float>();
    const Eigen::RowVectorXf row = turned * model_.basis.middleRows(3 * i, 3);
    a.row(j).head(k) = sigma * row.cast<double>().cwiseProduct(model_.column_scale.transpose());
    a.row(j).segment<3>(k) = arm.cross(nrm);
    a.row(j).segment<3>(k + 3) = nrm;
    a(j, k + 6) = nrm.dot(arm);
    b[j] = matches.residual[static_cast<size_t>(j)];
  }
  const Eigen::VectorXd lm_c = landmark_basis_ * c;
  landmark_sq = 0.0;
  for (Eigen::Index l = 0; l < nl; ++l) {
    const Eigen::RowVector3d s = landmark_base_.row(l) + lm_c.segment<3>(3 * l).transpose();
    const Eigen::RowVector3d p = sigma * (s - centre_) * rotation.transpose() + pivot;
    const Eigen::MatrixXd turned = sigma * rotation * landmark_basis_.middleRows(3 * l, 3);
    landmark_sq += (landmarks_.targets.row(l) - p).squaredNorm();
    for (int d = 0; d < 3; ++d) {
      const Eigen::Index row = m + 3 * l + d;
      const Eigen::RowVector3d e = Eigen::RowVector3d::Unit(d), arm = p - pivot;
      a.row(row).head(k) = sqrt_lw * turned.row(d);
      a.row(row).segment<3>(k) = sqrt_lw * arm.cross(e);
      a.row(row).segment<3>(k + 3) = sqrt_lw * e;
      a(row, k + 6) = sqrt_lw * arm[d];
      b[row] = sqrt_lw * (landmarks_.targets(l, d) - p[d]);
    }
  }
}

// The step: the normal equations with the prior, the coefficients kept in their bounds.
Eigen::VectorXd ShapeModelFit::solve(const Eigen::MatrixXd& a, const Eigen::VectorXd& b,
                                     const State& state) const {
  const Eigen::Index k = model_.basis.cols(), u = k + 7;
  const Eigen::VectorXd& c = state.out.coefficients;
  Eigen::MatrixXd hh = Eigen::MatrixXd::Zero(u, u);
  hh.selfadjointView<Eigen::Lower>().rankUpdate(a.transpose());
  hh = hh.selfadjointView<Eigen::Lower>();
  Eigen::VectorXd g = a.transpose() * b;
  hh.diagonal().head(k) += model_.prior;
  g.head(k) -= model_.prior.cwiseProduct(c);
  Eigen::VectorXd now(u);
  now << c, Eigen::VectorXd::Zero(7);
  return bounded_least_squares(hh, g, lo_ - now, hi_ - now);
}

// The step taken: coefficients and pose updated, the shape placed again. Returns the largest
// move of a fitted vertex.
double ShapeModelFit::move(const Eigen::VectorXd& delta, State& state) const {
  const Eigen::Index k = model_.basis.cols(), n = model_.base.rows();
  ShapeModelFitResult& out = state.out;
  out.coefficients += delta.head(k);
  const Eigen::Vector3d omega = delta.segment<3>(k);
  if (omega.norm() > 0.0) {
    out.rotation =
        Eigen::AngleAxisd(omega.norm(), omega.normalized()).toRotationMatrix() * out.rotation;
  }
  out.translation += delta.segment<3>(k + 3);
  out.scale *= 1.0 + delta[k + 6];
  const Eigen::VectorXf offsets =
      model_.basis * out.coefficients.cwiseProduct(model_.column_scale).cast<float>();
  Points moved(n, 3);
  double step_size = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::RowVector3d s =
        model_.base.row(i) + offsets.segment<3>(3 * i).cast<double>().transpose();
    moved.row(i) = out.scale * (s - centre_) * out.rotation.transpose() + centre_ +
                   out.translation.transpose();
    if (fitted_[i]) step_size = std::max(step_size, (moved.row(i) - state.x.row(i)).norm());
  }
  state.x = std::move(moved);
  return step_size;
}

}  // namespace mimic
