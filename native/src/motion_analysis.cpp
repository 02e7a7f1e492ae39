#include "mimic/motion_analysis.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "mimic/errors.h"

namespace mimic {

namespace {

constexpr double kDegrees = 180.0 / 3.14159265358979323846;

// Whether `angle` (degrees, [0, 360)) lies in [low - overlap, high + overlap], circularly.
bool within(double angle, double low, double high, double overlap) {
  const double lo = low - overlap, hi = high + overlap;
  for (double a : {angle - 360.0, angle, angle + 360.0}) {
    if (a >= lo && a <= hi) return true;
  }
  return false;
}

PlaneMotion project(const PointsRef& motion, int horizontal_axis, const MotionAnalysisOptions& o) {
  const Eigen::Index n = motion.rows();
  PlaneMotion p;
  p.horizontal = motion.col(horizontal_axis);
  p.vertical = motion.col(1);
  p.length_horizontal = p.horizontal.cwiseAbs();
  p.length_vertical = p.vertical.cwiseAbs();
  p.length_absolute.resize(n);
  p.orientation_deg.resize(n);
  p.quadrant.resize(n);
  p.quadrant_bits.resize(n);
  // Each vertex on its own: the same bits on any number of threads.
#pragma omp parallel for schedule(static)
  for (Eigen::Index i = 0; i < n; ++i) {
    const double h = p.horizontal[i], v = p.vertical[i];
    // Coordinates are bounded by kMaxCoordinate, so the squares cannot overflow.
    const double length = std::sqrt(h * h + v * v);
    p.length_absolute[i] = length;
    if (!(length >= o.min_motion_mm) || length == 0.0) {
      p.orientation_deg[i] = std::numeric_limits<double>::quiet_NaN();
      p.quadrant[i] = 0;
      p.quadrant_bits[i] = 0;
      continue;
    }
    double angle = std::atan2(v, h) * kDegrees;
    if (angle < 0.0) angle += 360.0;
    if (angle >= 360.0) angle -= 360.0;
    p.orientation_deg[i] = angle;
    const int q = v >= 0.0 ? (h >= 0.0 ? 1 : 2) : (h < 0.0 ? 3 : 4);
    p.quadrant[i] = q;
    int bits = 1 << (q - 1);
    for (int k = 0; k < 4; ++k) {
      if (within(angle, 90.0 * k, 90.0 * (k + 1), o.quadrant_overlap_deg)) bits |= 1 << k;
    }
    p.quadrant_bits[i] = bits;
  }
  return p;
}

// NumPy's default percentile: linear between the order statistics at (n - 1) * q.
double percentile(std::vector<double>& values, double q) {
  if (values.empty()) return 0.0;
  const double at = q * static_cast<double>(values.size() - 1);
  const auto lo = static_cast<size_t>(std::floor(at));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(lo), values.end());
  const double a = values[lo];
  if (hi == lo) return a;
  const double b =
      *std::min_element(values.begin() + static_cast<std::ptrdiff_t>(hi), values.end());
  return a + (b - a) * (at - static_cast<double>(lo));
}

LengthStatistics statistics_of(const Eigen::VectorXd& values,
                               const std::vector<Eigen::Index>& rows) {
  LengthStatistics s;
  if (rows.empty()) return s;
  std::vector<double> v(rows.size());
  double sum = 0.0;
  for (size_t k = 0; k < rows.size(); ++k) {
    v[k] = values[rows[k]];
    sum += v[k];
  }
  s.mean = sum / static_cast<double>(rows.size());
  s.median = percentile(v, 0.5);
  s.p95 = percentile(v, 0.95);
  return s;
}

PlaneStatistics plane_counts(const PlaneMotion& p, const std::vector<Eigen::Index>& rows) {
  PlaneStatistics s;
  const double n = static_cast<double>(rows.size());
  Eigen::Index moving = 0;
  for (Eigen::Index i : rows) {
    const int bits = p.quadrant_bits[i];
    if (bits == 0) {
      s.quadrants[4] += 1.0;
      continue;
    }
    ++moving;
    for (int k = 0; k < 4; ++k) {
      if (bits & (1 << k)) s.quadrants[static_cast<size_t>(k)] += 1.0;
    }
    const int bin = std::min(11, static_cast<int>(p.orientation_deg[i] / 30.0));
    s.orientation_histogram[static_cast<size_t>(bin)] += 1.0;
  }
  if (n > 0) {
    for (double& f : s.quadrants) f /= n;
  }
  if (moving > 0) {
    for (double& f : s.orientation_histogram) f /= static_cast<double>(moving);
  }
  return s;
}

}  // namespace

void MotionAnalysisOptions::check(const std::string& where) const {
  if (!(min_motion_mm >= 0.0) || !std::isfinite(min_motion_mm)) {
    throw InvalidInput(where + ": min_motion_mm must be finite and >= 0, got " +
                       std::to_string(min_motion_mm));
  }
  if (!(quadrant_overlap_deg >= 0.0) || !(quadrant_overlap_deg < 45.0)) {
    throw InvalidInput(where + ": quadrant_overlap_deg must lie in [0, 45), got " +
                       std::to_string(quadrant_overlap_deg));
  }
}

MotionAnalysis analyse_motion(const PointsRef& motion, const MotionAnalysisOptions& options) {
  const std::string where = __func__;
  options.check(where);
  detail::require_coordinates(motion, where, "motion");
  MotionAnalysis out;
  out.options = options;
  out.front = project(motion, 0, options);
  out.side = project(motion, 2, options);
  out.length_3d = motion.rowwise().norm();
  return out;
}

RegionStatistics region_statistics(const MotionAnalysis& analysis, const Mask& region) {
  const Eigen::Index n = analysis.length_3d.size();
  detail::require_one_per_vertex(region, n, __func__, "region");
  std::vector<Eigen::Index> rows;
  rows.reserve(static_cast<size_t>(region.count()));
  for (Eigen::Index i = 0; i < n; ++i) {
    if (region[i]) rows.push_back(i);
  }
  RegionStatistics s;
  s.vertices = static_cast<Eigen::Index>(rows.size());
  s.front = plane_counts(analysis.front, rows);
  s.side = plane_counts(analysis.side, rows);
  // The seven length statistics are independent: one job each.
  const std::array<std::pair<const Eigen::VectorXd*, LengthStatistics*>, 7> jobs{{
      {&analysis.front.length_absolute, &s.front.absolute},
      {&analysis.front.length_vertical, &s.front.vertical},
      {&analysis.front.length_horizontal, &s.front.horizontal},
      {&analysis.side.length_absolute, &s.side.absolute},
      {&analysis.side.length_vertical, &s.side.vertical},
      {&analysis.side.length_horizontal, &s.side.horizontal},
      {&analysis.length_3d, &s.motion_3d},
  }};
#pragma omp parallel for schedule(dynamic, 1)
  for (int k = 0; k < static_cast<int>(jobs.size()); ++k) {
    *jobs[static_cast<size_t>(k)].second = statistics_of(*jobs[static_cast<size_t>(k)].first, rows);
  }
  return s;
}

double motion_symmetry(const PointsRef& motion, const Eigen::VectorXi& mirror, const Mask& left) {
  const std::string where = __func__;
  const Eigen::Index n = motion.rows();
  detail::require_finite(motion, where, "motion");
  detail::require_one_per_vertex(left, n, where, "left region");
  if (mirror.size() != n) {
    throw InvalidInput(where + ": the mirror map has " + std::to_string(mirror.size()) +
                       " entries for " + std::to_string(n) + " vertices");
  }
  double differ = 0.0, move = 0.0;
  Eigen::Index count = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!left[i]) continue;
    const int p = mirror[i];
    if (p < 0 || p >= n) {
      throw InvalidInput(where + ": the mirror partner of vertex " + std::to_string(i) + " is " +
                         std::to_string(p) + ", outside [0, " + std::to_string(n) + ")");
    }
    Eigen::RowVector3d mirrored = motion.row(p);
    mirrored[0] = -mirrored[0];
    differ += (motion.row(i) - mirrored).norm();
    move += 0.5 * (motion.row(i).norm() + motion.row(p).norm());
    ++count;
  }
  if (count == 0) throw InvalidInput(where + ": the left region is empty");
  return move > 0.0 ? 1.0 - differ / move : 1.0;
}

}  // namespace mimic
