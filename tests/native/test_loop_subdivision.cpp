#include <gtest/gtest.h>

#include <cmath>

#include "fixtures.h"
#include "mimic/errors.h"
#include "mimic/loop_subdivision.h"
#include "refusals.h"

namespace mimic {
namespace {

using testing::icosahedron_faces;
using testing::icosahedron_vertices;

TEST(LoopSubdivision, IcosahedronCountsPerLevel) {
  const Points v = icosahedron_vertices();
  const Triangles f = icosahedron_faces();
  const int verts[] = {12, 42, 162, 642};
  for (int level = 0; level <= 3; ++level) {
    const LoopSubdivision loop(v.rows(), f, level);
    EXPECT_EQ(loop.num_refined_vertices(), verts[level]) << level;
    EXPECT_EQ(loop.refined_faces().rows(), 20 << (2 * level)) << level;
    EXPECT_EQ(loop.refine(v).rows(), verts[level]);
  }
}

TEST(LoopSubdivision, VertexIKeepsTemplateVertexIWithLoopsWeights) {
  // Valence 5: β = (5/8 − (3/8 + cos(2π/5)/4)²)/5. Neighbours of a unit icosahedron vertex v sum to
  // 5 v/√5 along v, so the refined vertex is (1 − 5β + 5β/√5) v, exactly on the same ray.
  const Points v = icosahedron_vertices();
  const LoopSubdivision loop(v.rows(), icosahedron_faces(), 1);
  const double pi = std::acos(-1.0);
  const double c = 3.0 / 8.0 + 0.25 * std::cos(2.0 * pi / 5.0);
  const double beta = (5.0 / 8.0 - c * c) / 5.0;
  const double k = 1.0 - 5.0 * beta + 5.0 * beta / std::sqrt(5.0);
  const Points r = loop.refine(v);
  for (Eigen::Index i = 0; i < v.rows(); ++i) {
    EXPECT_LT((r.row(i) - k * v.row(i)).norm(), 1e-12) << i;
  }
}

TEST(LoopSubdivision, AffineInvariantAndLinearRefinementTakesMidpoints) {
  const Points v = icosahedron_vertices();
  const Triangles f = icosahedron_faces();
  const LoopSubdivision loop(v.rows(), f, 2);
  const Eigen::RowVector3d t(3.0, -1.0, 7.0);
  const Points moved = v.rowwise() + t;
  EXPECT_LT(((loop.refine(moved).rowwise() - t) - loop.refine(v)).cwiseAbs().maxCoeff(), 1e-12);

  const LoopSubdivision one(v.rows(), f, 1);
  Attributes mask = Attributes::Zero(v.rows(), 1);
  mask(0, 0) = 1.0;
  const Attributes refined = one.refine_linear(mask);
  // Vertex 0 keeps its value; the 5 edge midpoints around it get 1/2; nothing else is touched.
  EXPECT_DOUBLE_EQ(refined(0, 0), 1.0);
  EXPECT_EQ((refined.array() == 0.5).count(), 5);
  EXPECT_NEAR(refined.sum(), 1.0 + 2.5, 1e-12);
}

TEST(LoopSubdivision, OpenMeshWithBoundaryStaysPlanar) {
  // A hexagonal fan in the z = 0 plane: its boundary is interpolated, and nothing leaves the plane.
  Points v(7, 3);
  v.row(0) << 0, 0, 0;
  for (int k = 0; k < 6; ++k) {
    const double a = k * std::acos(-1.0) / 3.0;
    v.row(k + 1) << std::cos(a), std::sin(a), 0.0;
  }
  Triangles f(6, 3);
  for (int k = 0; k < 6; ++k) f.row(k) << 0, k + 1, (k + 1) % 6 + 1;
  const LoopSubdivision loop(v.rows(), f, 2);
  const Points r = loop.refine(v);
  EXPECT_EQ(loop.refined_faces().rows(), 96);
  EXPECT_LT(r.col(2).cwiseAbs().maxCoeff(), 1e-15);
  // The centre of a regular fan stays where it is.
  EXPECT_LT(r.row(0).norm(), 1e-12);
}

TEST(LoopSubdivision, RefusesNonTrianglesAndBadTopology) {
  Faces quads(1, 4);
  quads << 0, 1, 2, 3;
  testing::expect_refused([&] { LoopSubdivision loop(4, quads, 1); }, {"triangulate"});
  const Triangles f = icosahedron_faces();
  EXPECT_THROW(LoopSubdivision(12, f, 4), InvalidInput);
  EXPECT_THROW(LoopSubdivision(12, f, -1), InvalidInput);
  EXPECT_THROW(LoopSubdivision(11, f, 1), InvalidInput);  // index 11 out of range
  Triangles degenerate = f;
  degenerate(3, 2) = degenerate(3, 0);
  EXPECT_THROW(LoopSubdivision(12, degenerate, 1), InvalidInput);
  EXPECT_THROW(LoopSubdivision(0, Triangles(0, 3), 1), InvalidInput);
  const LoopSubdivision loop(12, f, 1);
  EXPECT_THROW(loop.refine(icosahedron_vertices().topRows(10)), InvalidInput);
}

}  // namespace
}  // namespace mimic
