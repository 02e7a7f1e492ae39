#include <gtest/gtest.h>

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
