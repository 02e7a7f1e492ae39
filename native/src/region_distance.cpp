#include "mimic/region_distance.h"

#include <limits>
#include <queue>
#include <string>
#include <utility>
#include <vector>

#include "mimic/errors.h"

namespace mimic {

Eigen::VectorXd distance_from_region(const MeshTopology& topology, const PointsRef& vertices,
                                     const Mask& sources, double limit) {
  const std::string where = __func__;
  const Eigen::Index n = topology.num_vertices();
  if (vertices.rows() != n || sources.size() != n) {
    throw InvalidInput(where + ": the topology has " + std::to_string(n) +
                       " vertices, the "
                       "vertices " +
                       std::to_string(vertices.rows()) + " and the region " +
                       std::to_string(sources.size()));
  }
  if (!(limit >= 0.0)) throw InvalidInput(where + ": limit must be non-negative");
  detail::require_finite(vertices, where, "vertices");
  constexpr double inf = std::numeric_limits<double>::infinity();
  Eigen::VectorXd dist = Eigen::VectorXd::Constant(n, inf);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  for (Eigen::Index v = 0; v < n; ++v) {
    if (sources[v]) {
      dist[v] = 0.0;
      queue.emplace(0.0, static_cast<int>(v));
    }
  }
  const auto& nb = topology.neighbour_indices();
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (d > dist[v]) continue;
    for (int k = topology.ring_begin(v); k < topology.ring_end(v); ++k) {
      const int u = nb[static_cast<size_t>(k)];
      const double du = d + (vertices.row(u) - vertices.row(v)).norm();
      if (du < dist[u] && du <= limit) {
        dist[u] = du;
        queue.emplace(du, u);
      }
    }
  }
  return dist;
}

Eigen::VectorXi rings_from_region(const MeshTopology& topology, const Mask& sources,
                                  int max_rings) {
  const std::string where = __func__;
  const Eigen::Index n = topology.num_vertices();
  detail::require_one_per_vertex(sources, n, where, "region");
  detail::require_iterations(max_rings, where, "max_rings");
  Eigen::VectorXi rings = Eigen::VectorXi::Constant(n, max_rings + 1);
  std::vector<int> front;
  for (Eigen::Index v = 0; v < n; ++v) {
    if (sources[v]) {
      rings[v] = 0;
      front.push_back(static_cast<int>(v));
    }
  }
  const auto& nb = topology.neighbour_indices();
  std::vector<int> next;
  for (int k = 1; k <= max_rings && !front.empty(); ++k) {
    next.clear();
    for (int v : front) {
      for (int j = topology.ring_begin(v); j < topology.ring_end(v); ++j) {
        const int u = nb[static_cast<size_t>(j)];
        if (rings[u] > k) {
          rings[u] = k;
          next.push_back(u);
        }
      }
    }
    front.swap(next);
  }
  return rings;
}

}  // namespace mimic
