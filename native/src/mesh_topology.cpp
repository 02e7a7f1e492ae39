#include "mimic/mesh_topology.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdint>
#include <limits>
#include <memory>
#include <queue>
#include <string>
#include <utility>

#include "mimic/errors.h"
#include "mimic/mesh_boundary.h"

namespace mimic {

MeshTopology::MeshTopology(Eigen::Index num_vertices, const TrianglesRef& triangles)
    : triangles_(triangles) {
  const std::string where = "MeshTopology";
  detail::require_vertex_count(num_vertices, where);
  const Eigen::Index nf = triangles_.rows();
  for (Eigen::Index f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = triangles_(f, k);
      if (v < 0 || v >= num_vertices) {
        throw InvalidInput(where + ": triangle " + std::to_string(f) +
                           " has a vertex index outside [0, " + std::to_string(num_vertices) + ")");
      }
    }
    if (triangles_(f, 0) == triangles_(f, 1) || triangles_(f, 1) == triangles_(f, 2) ||
        triangles_(f, 2) == triangles_(f, 0)) {
      throw InvalidInput(where + ": triangle " + std::to_string(f) + " repeats a vertex");
    }
  }
  find_boundary(num_vertices, triangles_, boundary_edge_bits_, boundary_vertex_);
  // 1-rings in CSR form, neighbours sorted and unique: count, fill, then sort and compact.
  std::vector<int> count(static_cast<size_t>(num_vertices) + 1, 0);
  for (Eigen::Index f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) count[static_cast<size_t>(triangles_(f, k)) + 1] += 2;
  }
  for (size_t v = 1; v < count.size(); ++v) count[v] += count[v - 1];
  std::vector<int> raw(static_cast<size_t>(count.back()));
  std::vector<int> at(count.begin(), count.end() - 1);
  for (Eigen::Index f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const auto v = static_cast<size_t>(triangles_(f, k));
      raw[static_cast<size_t>(at[v]++)] = triangles_(f, (k + 1) % 3);
      raw[static_cast<size_t>(at[v]++)] = triangles_(f, (k + 2) % 3);
    }
  }
  offsets_.assign(static_cast<size_t>(num_vertices) + 1, 0);
  neighbours_.clear();
  neighbours_.reserve(raw.size() / 2 + 1);
  for (size_t v = 0; v + 1 < count.size(); ++v) {
    auto b = raw.begin() + count[v], e = raw.begin() + count[v + 1];
    std::sort(b, e);
    e = std::unique(b, e);
    if (b == e) ++isolated_;
    neighbours_.insert(neighbours_.end(), b, e);
    offsets_[v + 1] = static_cast<int>(neighbours_.size());
  }
}

Eigen::SparseMatrix<double> MeshTopology::graph_laplacian() const {
  const Eigen::Index n = num_vertices();
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(neighbours_.size() + static_cast<size_t>(n));
  for (Eigen::Index v = 0; v < n; ++v) {
    const int b = ring_begin(v), e = ring_end(v);
    t.emplace_back(static_cast<int>(v), static_cast<int>(v), static_cast<double>(e - b));
    for (int k = b; k < e; ++k) t.emplace_back(static_cast<int>(v), neighbours_[k], -1.0);
  }
  Eigen::SparseMatrix<double> l(n, n);
  l.setFromTriplets(t.begin(), t.end());
  return l;
}

}  // namespace mimic
