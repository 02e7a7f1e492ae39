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
#include "mimic/errors.h"
#include "mimic/mesh_topology.h"
#include "mimic/normals.h"
#include "mimic/projection.h"

namespace mimic {

namespace {

void require_size(Eigen::Index got, Eigen::Index want, const std::string& where,
                  const std::string& what) {
  if (got != want) {
    throw InvalidInput(where + ": " + what + " has " + std::to_string(got) + " entries, needs " +
                       std::to_string(want));
  }
}

constexpr Eigen::Index kMinMatches = 10;

using detail::median;

}  // namespace

Eigen::VectorXd bounded_least_squares(const Eigen::MatrixXd& h, const Eigen::VectorXd& g,
                                      const Eigen::VectorXd& lower, const Eigen::VectorXd& upper) {
  const std::string where = __func__;
  const Eigen::Index k = g.size();
  if (h.rows() != k || h.cols() != k) throw InvalidInput(where + ": H must be K by K for K = |g|");
  require_size(lower.size(), k, where, "lower");
  require_size(upper.size(), k, where, "upper");
  if ((lower.array() > upper.array()).any() || lower.hasNaN() || upper.hasNaN()) {
    throw InvalidInput(where + ": every lower bound must be at most its upper bound");
  }
  detail::require_finite(h, where, "H");
  detail::require_finite(g, where, "g");
  if (k == 0) return Eigen::VectorXd();  // nothing to solve for
  const Eigen::Array<bool, Eigen::Dynamic, 1> fixed = lower.array() == upper.array();
  Eigen::Array<bool, Eigen::Dynamic, 1> held = fixed;
  Eigen::VectorXd at = fixed.select(lower, Eigen::VectorXd::Zero(k));
  Eigen::VectorXd x(k);
  const double eps = 1e-12 * std::max(1.0, g.cwiseAbs().maxCoeff());
  for (Eigen::Index round = 0; round < 4 * k + 10; ++round) {
    std::vector<Eigen::Index> free, hold;
    for (Eigen::Index i = 0; i < k; ++i) (held[i] ? hold : free).push_back(i);
    x = held.select(at, Eigen::VectorXd::Zero(k));
    if (!free.empty()) {
      const auto f = static_cast<Eigen::Index>(free.size());
      Eigen::MatrixXd hff(f, f);
      Eigen::VectorXd rhs(f);
      for (Eigen::Index a = 0; a < f; ++a) {
        rhs[a] = g[free[static_cast<size_t>(a)]];
        for (Eigen::Index j : hold) rhs[a] -= h(free[static_cast<size_t>(a)], j) * at[j];
        for (Eigen::Index b = 0; b < f; ++b) {
          hff(a, b) = h(free[static_cast<size_t>(a)], free[static_cast<size_t>(b)]);
        }
      }
      const Eigen::VectorXd xf = hff.ldlt().solve(rhs);
      for (Eigen::Index a = 0; a < f; ++a) x[free[static_cast<size_t>(a)]] = xf[a];
    }
    bool out = false;
    for (Eigen::Index i : free) {
      if (x[i] < lower[i] || x[i] > upper[i]) {
        at[i] = std::clamp(x[i], lower[i], upper[i]);
        held[i] = out = true;
      }
    }
    if (out) continue;
    const Eigen::VectorXd grad = h * x - g;
    Eigen::Index back = -1;
    for (Eigen::Index i : hold) {
      if (fixed[i]) continue;
      const bool inward =
          (at[i] <= lower[i] && grad[i] < -eps) || (at[i] >= upper[i] && grad[i] > eps);
      if (inward && (back < 0 || std::abs(grad[i]) > std::abs(grad[back]))) back = i;
    }
    if (back < 0) break;
    held[back] = false;
  }
  return x.cwiseMax(lower).cwiseMin(upper);
}

ShapeModelFitResult fit_shape_model(const PointsRef& base, const ShapeBasisRef& basis,
                                    const Eigen::VectorXd& column_scale,
                                    const Eigen::VectorXd& prior, const Eigen::VectorXd& lower,
                                    const Eigen::VectorXd& upper, const TrianglesRef& triangles,
                                    const Mask& fitted, const TriangleBvh& scan,
                                    const LandmarkConstraints& landmarks,
                                    const ShapeModelFitOptions& o) {
  const std::string where = __func__;
  const Eigen::Index n = base.rows(), k = basis.cols(), nl = landmarks.corners.rows();
  require_size(basis.rows(), 3 * n, where, "the basis (3 rows a vertex)");
  require_size(column_scale.size(), k, where, "column_scale");
  require_size(prior.size(), k, where, "prior");
  require_size(lower.size(), k, where, "lower");
  require_size(upper.size(), k, where, "upper");
  detail::require_one_per_vertex(fitted, n, where, "fitted region");
  detail::require_finite(base, where, "base");
  detail::require_finite(basis, where, "basis");
  detail::require_finite(column_scale, where, "column_scale");
  detail::require_finite(prior, where, "prior");
  if (lower.hasNaN() || upper.hasNaN() || (lower.array() > upper.array()).any()) {
    throw InvalidInput(where + ": every lower bound must be at most its upper bound");
  }
  detail::require_triangle_indices(triangles, n, where);
  landmarks.validate(n, where);
  detail::require_iterations(o.iterations, where, "iterations", 1, detail::kMaxSolverIterations);
  if (fitted.count() == 0) throw InvalidInput(where + ": no vertex is in the fitted region");
  // Unknowns: the coefficients, then a turn, a move and a change of scale.
  const Eigen::Index u = k + 7;
  Eigen::VectorXd lo(u), hi(u);
  lo << lower, Eigen::VectorXd::Constant(7, -std::numeric_limits<double>::infinity());
  hi << upper, Eigen::VectorXd::Constant(7, std::numeric_limits<double>::infinity());
  if (!o.fit_scale) lo[u - 1] = hi[u - 1] = 0.0;

  // The landmarks' own basis: 3 rows of K per landmark.
  Eigen::MatrixXd lm_basis = Eigen::MatrixXd::Zero(3 * nl, k);
  Points lm_base = Points::Zero(nl, 3);
  for (Eigen::Index l = 0; l < nl; ++l) {
    for (int c = 0; c < 3; ++c) {
      const int v = landmarks.corners(l, c);
      const double w = landmarks.weights(l, c);
      lm_base.row(l) += w * base.row(v);
      lm_basis.middleRows(3 * l, 3) += w * basis.middleRows(3 * v, 3).cast<double>();
    }
  }
  lm_basis = lm_basis * column_scale.asDiagonal();

  ShapeModelFitResult out;
  out.coefficients = Eigen::VectorXd::Zero(k);
  Eigen::VectorXd& c = out.coefficients;
  Eigen::Matrix3d& rotation = out.rotation;
  Eigen::Vector3d& translation = out.translation;
  double& sigma = out.scale;
  Eigen::RowVector3d centre = Eigen::RowVector3d::Zero();
  for (Eigen::Index i = 0; i < n; ++i) {
    if (fitted[i]) centre += base.row(i);
  }
  centre /= static_cast<double>(fitted.count());
  out.centre = centre.transpose();
  const double sqrt_lw = std::sqrt(o.landmark_weight);
  Points x = base;
  bool oriented = false;
  for (int step = 0; step < o.iterations; ++step) {
    const Points normals = vertex_normals(x, triangles);
    const SurfaceHits hits = closest_points_of(scan, x, fitted, o.rejection.max_distance);
    if (!oriented) {
      out.orientation = scan_orientation(hits, normals, o.rejection.max_distance);
      oriented = true;
    }
    const Mask accepted =
        reject_matches(hits, normals, out.orientation, o.rejection, fitted).accepted;
    std::vector<Eigen::Index> ok;
    std::vector<double> r;
    for (Eigen::Index i = 0; i < n; ++i) {
      if (!accepted[i]) continue;
      ok.push_back(i);
      r.push_back(hits.normals.row(i).dot(hits.points.row(i) - x.row(i)));
    }
    // (Trimmed only when there are more matches than the fewest a step may use, so that the
    // median and its deviation mean something.)
    if (o.trim_deviations > 0.0 && static_cast<Eigen::Index>(r.size()) > kMinMatches) {
      const double med = median(r);
      std::vector<double> dev(r.size());
      for (size_t j = 0; j < r.size(); ++j) dev[j] = std::abs(r[j] - med);
      const double keep = std::max(o.trim_deviations * 1.4826 * median(dev), o.trim_floor);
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
    // A quarter of the model's components, and never fewer than kMinMatches: too few points
    // of the surface to say anything about the shape.
    if (m < std::max<Eigen::Index>(k / 4, kMinMatches)) {
      throw InvalidInput(where + ": the model found only " + std::to_string(m) +
                         " matches on the scan (is the scan of a face, and are its landmarks "
                         "right?)");
    }
    // x = σ R (s − centre) + centre + t turns and scales about pivot = centre + t: a step's
    // rows are d(n·x)/dc = σ (Rᵀn)·basis, d/dω = (x − pivot) × n, d/dt = n, d/dσ = n·(x − pivot).
    const Eigen::RowVector3d pivot = centre + translation.transpose();
    Eigen::MatrixXd a(m + 3 * nl, u);
    Eigen::VectorXd b(m + 3 * nl);
#pragma omp parallel for schedule(static)
    for (Eigen::Index j = 0; j < m; ++j) {
      const Eigen::Index i = ok[static_cast<size_t>(j)];
      const Eigen::RowVector3d nrm = hits.normals.row(i), arm = x.row(i) - pivot;
      const Eigen::RowVector3f turned = (nrm * rotation).cast<float>();
      const Eigen::RowVectorXf row = turned * basis.middleRows(3 * i, 3);
      a.row(j).head(k) = sigma * row.cast<double>().cwiseProduct(column_scale.transpose());
      a.row(j).segment<3>(k) = arm.cross(nrm);
      a.row(j).segment<3>(k + 3) = nrm;
      a(j, k + 6) = nrm.dot(arm);
      b[j] = r[static_cast<size_t>(j)];
    }
    const Eigen::VectorXd lm_c = lm_basis * c;
    double lm_sq = 0.0;
    for (Eigen::Index l = 0; l < nl; ++l) {
      const Eigen::RowVector3d s = lm_base.row(l) + lm_c.segment<3>(3 * l).transpose();
      const Eigen::RowVector3d p = sigma * (s - centre) * rotation.transpose() + pivot;
      const Eigen::MatrixXd turned = sigma * rotation * lm_basis.middleRows(3 * l, 3);
      lm_sq += (landmarks.targets.row(l) - p).squaredNorm();
      for (int d = 0; d < 3; ++d) {
        const Eigen::Index row = m + 3 * l + d;
        const Eigen::RowVector3d e = Eigen::RowVector3d::Unit(d), arm = p - pivot;
        a.row(row).head(k) = sqrt_lw * turned.row(d);
        a.row(row).segment<3>(k) = sqrt_lw * arm.cross(e);
        a.row(row).segment<3>(k + 3) = sqrt_lw * e;
        a(row, k + 6) = sqrt_lw * arm[d];
        b[row] = sqrt_lw * (landmarks.targets(l, d) - p[d]);
      }
    }
    Eigen::MatrixXd hh = Eigen::MatrixXd::Zero(u, u);
    hh.selfadjointView<Eigen::Lower>().rankUpdate(a.transpose());
    hh = hh.selfadjointView<Eigen::Lower>();
    Eigen::VectorXd g = a.transpose() * b;
    hh.diagonal().head(k) += prior;
    g.head(k) -= prior.cwiseProduct(c);
    Eigen::VectorXd now(u);
    now << c, Eigen::VectorXd::Zero(7);
    const Eigen::VectorXd delta = bounded_least_squares(hh, g, lo - now, hi - now);
    c += delta.head(k);
    const Eigen::Vector3d omega = delta.segment<3>(k);
    if (omega.norm() > 0.0) {
      rotation = Eigen::AngleAxisd(omega.norm(), omega.normalized()).toRotationMatrix() * rotation;
    }
    translation += delta.segment<3>(k + 3);
    sigma *= 1.0 + delta[k + 6];
    const Eigen::VectorXf offsets = basis * c.cwiseProduct(column_scale).cast<float>();
    Points moved(n, 3);
    double step_size = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::RowVector3d s =
          base.row(i) + offsets.segment<3>(3 * i).cast<double>().transpose();
      moved.row(i) = sigma * (s - centre) * rotation.transpose() + centre + translation.transpose();
      if (fitted[i]) step_size = std::max(step_size, (moved.row(i) - x.row(i)).norm());
    }
    x = std::move(moved);
    double rr = 0.0;
    for (double v : r) rr += v * v;
    out.iterations.push_back({m, std::sqrt(rr / static_cast<double>(m)),
                              nl > 0 ? std::sqrt(lm_sq / static_cast<double>(nl)) : 0.0,
                              step_size});
    if (step_size < o.tolerance) break;
  }
  out.vertices = std::move(x);
  return out;
}

}  // namespace mimic
