#include "mimic/mesh_topology.h"

#include <omp.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdint>
#include <limits>
#include <memory>
#include <queue>
#include <string>
#include <utility>

#include "mimic/errors.h"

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

namespace {

// A 64-bit mix of a vertex index (the splitmix64 finaliser): a bijection whose outputs behave
// as independent random words.
inline std::uint64_t vertex_hash(int v) {
  std::uint64_t z = static_cast<std::uint64_t>(static_cast<std::uint32_t>(v)) + 0x9e3779b97f4a7c15u;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
  return z ^ (z >> 31);
}

}  // namespace

void find_boundary(Eigen::Index num_vertices, const TrianglesRef& triangles,
                   std::vector<unsigned char>& edge_bits, std::vector<bool>& boundary_vertices) {
  const Eigen::Index nf = triangles.rows();
  const auto nv = static_cast<size_t>(num_vertices);
  // First, which vertices can lie on a boundary edge, in one pass and a word a vertex. At an
  // inner vertex every edge is used as often from it as towards it (once each way where the
  // mesh is an oriented manifold), so the hashes of the half-edges' far ends, added for those
  // that leave the vertex and taken away for those that arrive, cancel. An edge used once
  // leaves its hash at both its ends, and the sum is zero only if other hashes cancel it
  // exactly, for independent 64-bit words a chance of 2^-64 a vertex. So a vertex whose sum is
  // zero has no boundary edge, and the rest (the rims of holes, and where the orientation flips
  // or the mesh is not manifold) are checked exactly below. A triangle that repeats a corner
  // has an edge from a vertex to itself, which the sums cannot see: its corners are checked.
  // Each thread sums its triangles' terms, the first into `sum`, the others into words of
  // their own, which are then added vertex by vertex in parallel (integers: in any order).
  std::unique_ptr<std::uint64_t[]> sum(new std::uint64_t[nv]);
  std::vector<std::unique_ptr<std::uint64_t[]>> others;
  std::vector<Eigen::Index> repeats;
#pragma omp parallel
  {
#pragma omp single
    others.resize(static_cast<size_t>(omp_get_num_threads() - 1));
    const int me = omp_get_thread_num();
    std::uint64_t* mine = sum.get();
    if (me > 0) {
      std::unique_ptr<std::uint64_t[]>& own = others[static_cast<size_t>(me - 1)];
      own.reset(new std::uint64_t[nv]);
      mine = own.get();
    }
    std::fill(mine, mine + nv, std::uint64_t{0});
    std::vector<Eigen::Index> my_repeats;
#pragma omp for schedule(static)
    for (Eigen::Index f = 0; f < nf; ++f) {
      const int a = triangles(f, 0), b = triangles(f, 1), c = triangles(f, 2);
      const std::uint64_t ha = vertex_hash(a), hb = vertex_hash(b), hc = vertex_hash(c);
      mine[a] += hb - hc;  // a -> b leaves a, c -> a arrives
      mine[b] += hc - ha;
      mine[c] += ha - hb;
      if (a == b || b == c || c == a) my_repeats.push_back(f);
    }
#pragma omp critical
    repeats.insert(repeats.end(), my_repeats.begin(), my_repeats.end());
#pragma omp for schedule(static)
    for (std::ptrdiff_t v = 0; v < static_cast<std::ptrdiff_t>(nv); ++v) {
      for (const auto& o : others) sum[v] += o[v];
    }
  }
  others.clear();
  for (Eigen::Index f : repeats) {
    for (int k = 0; k < 3; ++k) sum[static_cast<size_t>(triangles(f, k))] |= 1;  // not zero
  }
  // The candidates, numbered in order: sum[v] becomes v's number, or kInner.
  constexpr std::uint64_t kInner = ~std::uint64_t{0};
  std::uint64_t candidates = 0;
  for (size_t v = 0; v < nv; ++v) sum[v] = sum[v] != 0 ? candidates++ : kInner;
  // The triangles with a candidate corner, the only ones that can hold a boundary edge.
  std::vector<Eigen::Index> near;
  if (candidates > 0) {
    for (Eigen::Index f = 0; f < nf; ++f) {
      if ((sum[static_cast<size_t>(triangles(f, 0))] & sum[static_cast<size_t>(triangles(f, 1))] &
           sum[static_cast<size_t>(triangles(f, 2))]) != kInner) {
        near.push_back(f);
      }
    }
  }
  edge_bits.assign(static_cast<size_t>(nf), 0);
  boundary_vertices.assign(nv, false);
  if (candidates == 0) return;
  // Then the exact count, over the half-edges between two candidates only (a boundary edge's
  // ends are both candidates): bucket them under their smaller vertex (a counting sort), sort
  // each small bucket by the larger one, and an undirected edge that appears once is a boundary.
  auto bucket_of = [&](int a, int b) -> std::uint64_t {
    const std::uint64_t ra = sum[static_cast<size_t>(a)], rb = sum[static_cast<size_t>(b)];
    if (ra == kInner || rb == kInner) return kInner;
    return sum[static_cast<size_t>(std::min(a, b))];
  };
  std::vector<int> start(static_cast<size_t>(candidates) + 1, 0);
  for (Eigen::Index f : near) {
    for (int k = 0; k < 3; ++k) {
      const std::uint64_t r = bucket_of(triangles(f, k), triangles(f, (k + 1) % 3));
      if (r != kInner) ++start[static_cast<size_t>(r) + 1];
    }
  }
  for (size_t r = 1; r < start.size(); ++r) start[r] += start[r - 1];
  struct HalfEdge {
    int other;
    int id;  // 3 * face + corner
  };
  const auto half_edges = static_cast<size_t>(start.back());
  std::unique_ptr<HalfEdge[]> bucket(new HalfEdge[half_edges]);  // every slot written below
  std::vector<int> at(start.begin(), start.end() - 1);
  for (Eigen::Index f : near) {
    for (int k = 0; k < 3; ++k) {
      const int a = triangles(f, k), b = triangles(f, (k + 1) % 3);
      const std::uint64_t r = bucket_of(a, b);
      if (r == kInner) continue;
      bucket[static_cast<size_t>(at[static_cast<size_t>(r)]++)] = {std::max(a, b),
                                                                   static_cast<int>(3 * f + k)};
    }
  }
  for (size_t r = 0; r + 1 < start.size(); ++r) {
    HalfEdge* const b = bucket.get() + start[r];
    HalfEdge* const e = bucket.get() + start[r + 1];
    std::sort(b, e, [](const HalfEdge& x, const HalfEdge& y) { return x.other < y.other; });
    for (HalfEdge* i = b; i != e;) {
      HalfEdge* j = i + 1;
      while (j != e && j->other == i->other) ++j;
      if (j - i == 1) {
        const int f = i->id / 3, k = i->id % 3;
        edge_bits[static_cast<size_t>(f)] |= static_cast<unsigned char>(1u << k);
        boundary_vertices[static_cast<size_t>(triangles(f, k))] = true;
        boundary_vertices[static_cast<size_t>(triangles(f, (k + 1) % 3))] = true;
      }
      i = j;
    }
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

Points face_normals(const PointsRef& vertices, const TrianglesRef& triangles) {
  detail::require_triangle_indices(triangles, vertices.rows(), __func__);
  Points n(triangles.rows(), 3);
#pragma omp parallel for schedule(static)
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    const Eigen::RowVector3d a = vertices.row(triangles(f, 0));
    const Eigen::RowVector3d c =
        (vertices.row(triangles(f, 1)) - a).cross(vertices.row(triangles(f, 2)) - a);
    const double len = c.norm();
    n.row(f) = len > 0.0 ? Eigen::RowVector3d(c / len) : Eigen::RowVector3d::Zero();
  }
  return n;
}

Points vertex_normals(const PointsRef& vertices, const TrianglesRef& triangles) {
  detail::require_triangle_indices(triangles, vertices.rows(), __func__);
  // Each thread owns a range of vertices: it zeroes them, sums over every face the
  // area-weighted normals that fall on them, and normalises them. No buffer per thread, no
  // wait for the others, and each vertex's sum is taken in face order, the same on any number
  // of threads.
  const Eigen::Index nv = vertices.rows();
  Points n(nv, 3);
#pragma omp parallel
  {
    const Eigen::Index threads = omp_get_num_threads(), me = omp_get_thread_num();
    const Eigen::Index v0 = nv * me / threads, v1 = nv * (me + 1) / threads;
    n.middleRows(v0, v1 - v0).setZero();
    const auto span = static_cast<unsigned>(v1 - v0);
    auto mine = [&](int v) { return static_cast<unsigned>(v - v0) < span; };
    for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
      const int i = triangles(f, 0), j = triangles(f, 1), k = triangles(f, 2);
      const bool oi = mine(i), oj = mine(j), ok = mine(k);
      if (!(oi || oj || ok)) continue;
      const Eigen::RowVector3d a = vertices.row(i);
      // The unnormalised cross product weights each face by twice its area.
      const Eigen::RowVector3d c = (vertices.row(j) - a).cross(vertices.row(k) - a);
      if (oi) n.row(i) += c;
      if (oj) n.row(j) += c;
      if (ok) n.row(k) += c;
    }
    for (Eigen::Index v = v0; v < v1; ++v) {
      const double len = n.row(v).norm();
      if (len > 0.0) n.row(v) /= len;
    }
  }
  return n;
}

Eigen::Index count_flipped_triangles(const PointsRef& reference, const PointsRef& deformed,
                                     const TrianglesRef& triangles) {
  if (reference.rows() != deformed.rows()) {
    throw InvalidInput(std::string{__func__} + ": reference has " +
                       std::to_string(reference.rows()) + " vertices but deformed has " +
                       std::to_string(deformed.rows()));
  }
  detail::require_triangle_indices(triangles, reference.rows(), __func__);
  const Points a = face_normals(reference, triangles);
  const Points b = face_normals(deformed, triangles);
  Eigen::Index flipped = 0;
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    if (!(a.row(f).dot(b.row(f)) > 0.0)) ++flipped;
  }
  return flipped;
}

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
