#pragma once
/// @file distance_point_triangle.h
/// The point of a triangle nearest to a query point, exact in double, as barycentric weights.
/// Inline: it is the inner loop of every closest-point query.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace mimic {

/// The point of the segments ab, bc and ca nearest to p, as barycentric weights (wa, wb, wc) of
/// the triangle they bound: what a triangle with no area (a corner repeated, or its corners on
/// a line) is.
inline Eigen::Vector3d closest_point_on_edges(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                              const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d* corner[3] = {&a, &b, &c};
  Eigen::Vector3d best(1.0, 0.0, 0.0);
  double best_d2 = (p - a).squaredNorm();
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d& x = *corner[k];
    const Eigen::Vector3d e = *corner[(k + 1) % 3] - x;
    const double ee = e.squaredNorm();
    const double t = ee > 0.0 ? std::clamp((p - x).dot(e) / ee, 0.0, 1.0) : 0.0;
    const double d2 = (x + t * e - p).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best.setZero();
      best[k] = 1.0 - t;
      best[(k + 1) % 3] = t;
    }
  }
  return best;
}

/// The point of triangle (a, b, c) closest to p, as barycentric weights (wa, wb, wc). A weight
/// is exactly zero when the point lies on the opposite edge or at a corner. A triangle with no
/// area is its edges. Inline: it is the inner loop of every closest-point query.
inline Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                                 const Eigen::Vector3d& b,
                                                 const Eigen::Vector3d& c) {
  // Voronoi regions of the triangle's features, tested in turn (Ericson, Real-Time Collision
  // Detection, 5.1.5). Its divisions are by squared edge lengths and the squared area, all
  // positive once the normal is not zero.
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  if (!(ab.cross(ac).squaredNorm() > 0.0)) return closest_point_on_edges(p, a, b, c);
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return {1.0, 0.0, 0.0};
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return {0.0, 1.0, 0.0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    const double v = d1 / (d1 - d3);
    return {1.0 - v, v, 0.0};
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return {0.0, 0.0, 1.0};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    const double w = d2 / (d2 - d6);
    return {1.0 - w, 0.0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0.0, 1.0 - w, w};
  }
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0.0)) return {1.0, 0.0, 0.0};  // degenerate triangle
  const double v = vb / denom, w = vc / denom;
  return {1.0 - v - w, v, w};
}

}  // namespace mimic
