#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <random>
#include <utility>
#include <vector>

#include "fixtures.h"
#include "mimic/errors.h"
#include "mimic/mesh_boundary.h"
#include "mimic/mesh_topology.h"

namespace mimic {
namespace {

using namespace mimic::testing;

TEST(MeshBoundary, GridBoundaryIsItsRim) {
  Points v;
  Triangles f;
  grid(3, v, f);
  const MeshTopology t(v.rows(), f);
  int boundary = 0, bits = 0;
  for (bool b : t.boundary_vertices()) boundary += b;
  for (unsigned char m : t.boundary_edge_bits()) bits += __builtin_popcount(m);
  EXPECT_EQ(boundary, 12);  // 16 vertices, 4 inside
  EXPECT_EQ(bits, 12);      // 4 sides of 3 edges
  EXPECT_FALSE(t.boundary_vertices()[5]);
  EXPECT_TRUE(t.boundary_vertices()[0]);
}

// The boundary by definition: an undirected edge that appears in one triangle only.
void boundary_by_counting(Eigen::Index nv, const Triangles& f, std::vector<unsigned char>& bits,
                          std::vector<bool>& vertices) {
  std::map<std::pair<int, int>, int> uses;
  auto edge = [&](Eigen::Index t, int k) {
    const int a = f(t, k), b = f(t, (k + 1) % 3);
    return std::pair{std::min(a, b), std::max(a, b)};
  };
  for (Eigen::Index t = 0; t < f.rows(); ++t) {
    for (int k = 0; k < 3; ++k) ++uses[edge(t, k)];
  }
  bits.assign(static_cast<size_t>(f.rows()), 0);
  vertices.assign(static_cast<size_t>(nv), false);
  for (Eigen::Index t = 0; t < f.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      if (uses[edge(t, k)] != 1) continue;
      bits[static_cast<size_t>(t)] |= static_cast<unsigned char>(1u << k);
      vertices[static_cast<size_t>(f(t, k))] = true;
      vertices[static_cast<size_t>(f(t, (k + 1) % 3))] = true;
    }
  }
}

TEST(MeshBoundary, BoundaryOfAwkwardMeshesMatchesAnEdgeCount) {
  // find_boundary checks exactly only the vertices its hash sums flag: each of these meshes
  // flags vertices another way (holes, orientation flips, edges of three or four triangles,
  // triangles that repeat a corner, no shared vertices at all).
  Points v;
  Triangles grid_faces;
  grid(12, v, grid_faces);
  const Eigen::Index nv = v.rows();
  std::mt19937 rng(7);
  std::vector<std::pair<const char*, Triangles>> meshes;
  meshes.emplace_back("grid", grid_faces);
  Triangles holes(grid_faces.rows(), 3);
  Eigen::Index kept = 0;
  for (Eigen::Index t = 0; t < grid_faces.rows(); ++t) {
    if (rng() % 6 != 0) holes.row(kept++) = grid_faces.row(t);
  }
  meshes.emplace_back("holes", holes.topRows(kept));
  Triangles flipped = grid_faces;
  for (Eigen::Index t = 0; t < flipped.rows(); ++t) {
    if (rng() % 3 == 0) std::swap(flipped(t, 1), flipped(t, 2));
  }
  meshes.emplace_back("a third turned over", flipped);
  Triangles extra(grid_faces.rows() + 40, 3);
  extra.topRows(grid_faces.rows()) = grid_faces;
  for (Eigen::Index t = grid_faces.rows(); t < extra.rows(); ++t) {
    extra.row(t) = grid_faces.row(rng() % grid_faces.rows());  // an edge used three times
    if (t % 2 == 0) std::swap(extra(t, 0), extra(t, 1));
  }
  meshes.emplace_back("repeated triangles", extra);
  Triangles repeats = grid_faces;
  for (int i = 0; i < 30; ++i) {
    const auto t = static_cast<Eigen::Index>(rng() % repeats.rows());
    repeats(t, rng() % 3) = repeats(t, rng() % 3);
  }
  meshes.emplace_back("repeated corners", repeats);
  meshes.emplace_back("icosahedron", icosahedron_faces());
  Triangles closed_and_a_spike(21, 3);  // its edge 0 -> 0 is used once; 0 -> 1 and 1 -> 0 cancel
  closed_and_a_spike << icosahedron_faces(), 0, 0, 1;
  meshes.emplace_back("icosahedron and (0, 0, 1)", closed_and_a_spike);
  Triangles soup(50, 3);
  for (int t = 0; t < 50; ++t) soup.row(t) << 3 * t, 3 * t + 1, 3 * t + 2;
  meshes.emplace_back("soup", soup);
  for (const auto& [name, f] : meshes) {
    const Eigen::Index n = std::max<Eigen::Index>(nv, f.maxCoeff() + 1);
    std::vector<unsigned char> bits, want_bits;
    std::vector<bool> vertices, want_vertices;
    find_boundary(n, f, bits, vertices);
    boundary_by_counting(n, f, want_bits, want_vertices);
    EXPECT_EQ(bits, want_bits) << name;
    EXPECT_EQ(vertices, want_vertices) << name;
  }
}

}  // namespace
}  // namespace mimic
