#include "mimic/smoothing.h"

#include <algorithm>
#include <string>
#include <vector>

#include "mimic/errors.h"
#include "mimic/region_distance.h"

namespace mimic {

namespace {

void check(const PointsRef& vertices, const MeshTopology& topology, const Mask& mask,
           int iterations, const std::string& where) {
  detail::require_topology_rows(vertices.rows(), topology, where);
  if (mask.size() != 0) detail::require_one_per_vertex(mask, vertices.rows(), where, "mask");
  detail::require_iterations(iterations, where, "iterations");
  detail::require_finite(vertices, where, "vertices");
}

void pass(const Points& in, Points& out, const MeshTopology& t, double factor, const Mask& mask) {
  const auto& nb = t.neighbour_indices();
#pragma omp parallel for schedule(static)
  for (Eigen::Index v = 0; v < in.rows(); ++v) {
    const int b = t.ring_begin(v), e = t.ring_end(v);
    if ((mask.size() != 0 && !mask[v]) || b == e) {
      out.row(v) = in.row(v);
      continue;
    }
    Eigen::RowVector3d mean = Eigen::RowVector3d::Zero();
    for (int k = b; k < e; ++k) mean += in.row(nb[static_cast<size_t>(k)]);
    mean /= static_cast<double>(e - b);
    out.row(v) = in.row(v) + factor * (mean - in.row(v));
  }
}

}  // namespace

Points laplacian_smooth(const PointsRef& vertices, const MeshTopology& topology, double factor,
                        int iterations, const Mask& mask) {
  check(vertices, topology, mask, iterations, __func__);
  Points a = vertices, b(vertices.rows(), 3);
  for (int it = 0; it < iterations; ++it) {
    pass(a, b, topology, factor, mask);
    a.swap(b);
  }
  return a;
}

Points taubin_smooth(const PointsRef& vertices, const MeshTopology& topology, double lambda,
                     double mu, int iterations, const Mask& mask) {
  const std::string where = __func__;
  check(vertices, topology, mask, iterations, where);
  if (!(lambda > 0.0) || !(mu < -lambda)) {
    throw InvalidInput(where + ": needs lambda > 0 and mu < -lambda (e.g. 0.5 and -0.53)");
  }
  Points a = vertices, b(vertices.rows(), 3);
  for (int it = 0; it < iterations; ++it) {
    pass(a, b, topology, lambda, mask);
    pass(b, a, topology, mu, mask);
  }
  return a;
}

Mask border_ring(const MeshTopology& topology, const Mask& region, int width) {
  const std::string where = __func__;
  const Eigen::Index n = topology.num_vertices();
  detail::require_one_per_vertex(region, n, where, "region");
  detail::require_iterations(width, where, "width", 1);
  const auto& nb = topology.neighbour_indices();
  Mask ring = Mask::Constant(n, false);
  for (Eigen::Index v = 0; v < n; ++v) {
    for (int k = topology.ring_begin(v); k < topology.ring_end(v); ++k) {
      if (region[nb[static_cast<size_t>(k)]] != region[v]) {
        ring[v] = true;
        break;
      }
    }
  }
  return (rings_from_region(topology, ring, width - 1).array() < width).matrix();
}

Points border_smooth(const PointsRef& vertices, const MeshTopology& topology, const Mask& region,
                     int passes, int width) {
  return laplacian_smooth(vertices, topology, 1.0, passes, border_ring(topology, region, width));
}

}  // namespace mimic
