#include <gtest/gtest.h>
#include <omp.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <utility>
#include <vector>

#include "fixtures.h"
#include "mimic/errors.h"
#include "mimic/mesh_topology.h"

namespace mimic {
namespace {

using namespace mimic::testing;

TEST(MeshTopology, IcosahedronIsClosedWithFiveNeighboursEach) {
  const MeshTopology t(12, icosahedron_faces());
  for (Eigen::Index v = 0; v < 12; ++v) {
    EXPECT_EQ(t.ring_end(v) - t.ring_begin(v), 5) << v;
    EXPECT_FALSE(t.boundary_vertices()[static_cast<size_t>(v)]);
  }
  EXPECT_EQ(t.num_isolated_vertices(), 0);
  const Eigen::SparseMatrix<double> l = t.graph_laplacian();
  EXPECT_NEAR((l * Eigen::VectorXd::Ones(12)).cwiseAbs().maxCoeff(), 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(l.coeff(0, 0), 5.0);
}

TEST(MeshTopology, GridBoundaryIsItsRim) {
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

TEST(MeshTopology, BoundaryOfAwkwardMeshesMatchesAnEdgeCount) {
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

TEST(MeshTopology, NormalsOfTheIcosahedronPointOutward) {
  const Points v = icosahedron_vertices();
  const Triangles f = icosahedron_faces();
  const Points fn = face_normals(v, f);
  for (Eigen::Index k = 0; k < f.rows(); ++k) {
    const Eigen::RowVector3d c = (v.row(f(k, 0)) + v.row(f(k, 1)) + v.row(f(k, 2))) / 3.0;
    EXPECT_GT(fn.row(k).dot(c), 0.0);
    EXPECT_NEAR(fn.row(k).norm(), 1.0, 1e-12);
  }
  // By symmetry each vertex normal is the vertex's own direction.
  EXPECT_LT((vertex_normals(v, f) - v).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(MeshTopology, VertexNormalsDoNotDependOnTheNumberOfThreads) {
  // Each vertex's sum is taken in face order whatever the threads: the same bits on 1, 2 or 3.
  Points v;
  Triangles f;
  cylinder(2.0, 3.0, 37, 23, v, f);
  for (Eigen::Index i = 0; i < v.rows(); ++i) v(i, 0) += 0.01 * std::sin(7.0 * i);  // uneven
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const Points one = vertex_normals(v, f);
  for (int t : {2, 3}) {
    omp_set_num_threads(t);
    EXPECT_TRUE((vertex_normals(v, f).array() == one.array()).all()) << t << " threads";
  }
  omp_set_num_threads(threads);
}

TEST(MeshTopology, CountsFlippedTriangles) {
  Points v;
  Triangles f;
  grid(2, v, f);
  EXPECT_EQ(count_flipped_triangles(v, v, f), 0);
  Points folded = v;
  folded.row(4) << 3.0, 3.0, 0.0;  // the centre pulled past the far corner: its fan folds over
  EXPECT_GT(count_flipped_triangles(v, folded, f), 0);
  Points mirrored = v;
  mirrored.col(0) *= -1.0;  // a mirror image turns every triangle over
  EXPECT_EQ(count_flipped_triangles(v, mirrored, f), f.rows());
}

TEST(MeshTopology, DistanceFromARegionAlongTheEdges) {
  Points v;
  Triangles f;
  grid(3, v, f);  // 4 by 4 vertices, spacing 1, row-major
  const MeshTopology t(v.rows(), f);
  Mask column0 = Mask::Constant(v.rows(), false);
  for (int r = 0; r < 4; ++r) column0[4 * r] = true;
  const Eigen::VectorXd d = distance_from_region(t, v, column0, 10.0);
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(d[4 * r + c], c, 1e-12) << r << "," << c;
  }
  // Beyond the limit: infinity; with no region, everything is.
  const Eigen::VectorXd near = distance_from_region(t, v, column0, 1.5);
  EXPECT_EQ(near[1], 1.0);
  EXPECT_TRUE(std::isinf(near[2]) && std::isinf(near[3]));
  EXPECT_TRUE(
      distance_from_region(t, v, Mask::Constant(v.rows(), false), 10.0).array().isInf().all());
  EXPECT_THROW(distance_from_region(t, v.topRows(5), column0, 1.0), InvalidInput);
  EXPECT_THROW(distance_from_region(t, v, column0, std::nan("")), InvalidInput);
}

TEST(MeshTopology, RingsFromARegion) {
  Points v;
  Triangles f;
  grid(3, v, f);  // 4 by 4 vertices; every vertex of column c is c edges from column 0
  const MeshTopology t(v.rows(), f);
  Mask column0 = Mask::Constant(v.rows(), false);
  for (int r = 0; r < 4; ++r) column0[4 * r] = true;
  const Eigen::VectorXi rings = rings_from_region(t, column0, 2);
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) EXPECT_EQ(rings[4 * r + c], std::min(c, 3)) << r << "," << c;
  }
  EXPECT_EQ(rings_from_region(t, Mask::Constant(v.rows(), false), 5).minCoeff(), 6);  // unreached
  EXPECT_THROW(rings_from_region(t, column0.head(3), 1), InvalidInput);
  EXPECT_THROW(rings_from_region(t, column0, -1), InvalidInput);
}

TEST(MeshTopology, RefusesBadTriangles) {
  Triangles f(1, 3);
  f << 0, 1, 5;
  EXPECT_THROW(MeshTopology(3, f), InvalidInput);
  f << 0, 1, 1;
  EXPECT_THROW(MeshTopology(3, f), InvalidInput);
  EXPECT_THROW(MeshTopology(0, Triangles(0, 3)), InvalidInput);
}

}  // namespace
}  // namespace mimic
