#include "mimic/mesh_boundary.h"

#include <omp.h>

#include <algorithm>
#include <cstdint>
#include <memory>
#include <vector>

namespace mimic {

namespace {

// A 64-bit mix of a vertex index (the splitmix64 finaliser): a bijection whose outputs behave
// as independent random words.
inline std::uint64_t vertex_hash(int v) {
  std::uint64_t z = static_cast<std::uint64_t>(static_cast<std::uint32_t>(v)) + 0x9e3779b97f4a7c15u;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
  return z ^ (z >> 31);
}

// A value of sum[] for a vertex that has no boundary edge.
constexpr std::uint64_t kInner = ~std::uint64_t{0};

// The vertices that may lie on a boundary edge, each numbered in order (sum[v] is v's number, or
// kInner), and how many there are.
std::uint64_t boundary_candidates(size_t nv, const TrianglesRef& triangles,
                                  std::unique_ptr<std::uint64_t[]>& sum) {
  const Eigen::Index nf = triangles.rows();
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
  sum.reset(new std::uint64_t[nv]);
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
  // The candidates, numbered in order.
  std::uint64_t candidates = 0;
  for (size_t v = 0; v < nv; ++v) sum[v] = sum[v] != 0 ? candidates++ : kInner;
  return candidates;
}

// The exact count, near the candidates only: edge_bits and boundary_vertices set for every edge
// that one triangle uses.
void count_edges_near(const TrianglesRef& triangles, const std::uint64_t* sum,
                      std::uint64_t candidates, std::vector<unsigned char>& edge_bits,
                      std::vector<bool>& boundary_vertices) {
  const Eigen::Index nf = triangles.rows();
  // The triangles with a candidate corner, the only ones that can hold a boundary edge.
  std::vector<Eigen::Index> near;
  for (Eigen::Index f = 0; f < nf; ++f) {
    if ((sum[static_cast<size_t>(triangles(f, 0))] & sum[static_cast<size_t>(triangles(f, 1))] &
         sum[static_cast<size_t>(triangles(f, 2))]) != kInner) {
      near.push_back(f);
    }
  }
  // The half-edges between two candidates only (a boundary edge's ends are both candidates):
  // bucket them under their smaller vertex (a counting sort), sort each small bucket by the
  // larger one, and an undirected edge that appears once is a boundary.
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

}  // namespace

void find_boundary(Eigen::Index num_vertices, const TrianglesRef& triangles,
                   std::vector<unsigned char>& edge_bits, std::vector<bool>& boundary_vertices) {
  const auto nv = static_cast<size_t>(num_vertices);
  std::unique_ptr<std::uint64_t[]> sum;
  const std::uint64_t candidates = boundary_candidates(nv, triangles, sum);
  edge_bits.assign(static_cast<size_t>(triangles.rows()), 0);
  boundary_vertices.assign(nv, false);
  if (candidates > 0)
    count_edges_near(triangles, sum.get(), candidates, edge_bits, boundary_vertices);
}

}  // namespace mimic
