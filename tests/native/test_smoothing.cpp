#include <gtest/gtest.h>

#include <cmath>

#include "fixtures.h"
#include "mimic/errors.h"
#include "mimic/mesh_topology.h"
#include "mimic/smoothing.h"

namespace mimic {
namespace {

using namespace mimic::testing;

TEST(Smoothing, ThesisLaplacianMovesHalfwayToTheRingMean) {
  Points v;
  Triangles f;
  grid(2, v, f);
  v(4, 2) = 3.0;  // the centre raised
  const MeshTopology t(v.rows(), f);
  const Points s = laplacian_smooth(v, t, 0.5, 1);
  // Its ring (6 neighbours in this triangulation) lies at z = 0: half of 3 remains.
  EXPECT_DOUBLE_EQ(s(4, 2), 1.5);
  Mask only_rim = Mask::Constant(v.rows(), true);
  only_rim[4] = false;
  EXPECT_DOUBLE_EQ(laplacian_smooth(v, t, 0.5, 1, only_rim)(4, 2), 3.0);
}

TEST(Smoothing, TaubinKeepsAPlaneAndShrinksLessThanLaplacian) {
  Points v;
  Triangles f;
  grid(8, v, f);
  const MeshTopology t(v.rows(), f);
  Points tilted = v;
  tilted.col(2) = 0.3 * v.col(0) - 0.2 * v.col(1);
  const Points tp = taubin_smooth(tilted, t, 0.5, -0.53, 10);
  // Interior vertices of a plane stay on it.
  for (Eigen::Index i = 0; i < v.rows(); ++i) {
    EXPECT_NEAR(tp(i, 2), 0.3 * tp(i, 0) - 0.2 * tp(i, 1), 1e-9);
  }
  const Points s = icosahedron_vertices();
  const MeshTopology ti(12, icosahedron_faces());
  const double lap = laplacian_smooth(s, ti, 0.5, 10).rowwise().norm().mean();
  const double tau = taubin_smooth(s, ti, 0.5, -0.53, 10).rowwise().norm().mean();
  EXPECT_LT(lap, 0.5);
  EXPECT_GT(tau, lap);
  EXPECT_THROW(taubin_smooth(s, ti, 0.5, -0.4, 1), InvalidInput);
}

TEST(Smoothing, BorderRingAndBorderSmooth) {
  Points v;
  Triangles f;
  grid(4, v, f);
  const MeshTopology t(v.rows(), f);
  Mask region = Mask::Constant(v.rows(), false);
  for (int i = 0; i <= 4; ++i)
    for (int j = 0; j <= 1; ++j) region[i * 5 + j] = true;  // columns 0 and 1
  const Mask ring = border_ring(t, region);
  for (int i = 0; i <= 4; ++i) {
    EXPECT_FALSE(ring[i * 5 + 0]);
    EXPECT_TRUE(ring[i * 5 + 1]);
    EXPECT_TRUE(ring[i * 5 + 2]);
    EXPECT_FALSE(ring[i * 5 + 3]);
  }
  EXPECT_EQ(border_ring(t, region, 2).count(), 20);
  Points step = v;
  for (int i = 0; i <= 4; ++i)
    for (int j = 2; j <= 4; ++j) step(i * 5 + j, 2) = 1.0;
  const Points smoothed = border_smooth(step, t, region, 2);
  EXPECT_GT(smoothed(2 * 5 + 1, 2), 0.0);  // the step spread into the ring
  EXPECT_LT(smoothed(2 * 5 + 2, 2), 1.0);
  EXPECT_DOUBLE_EQ(smoothed(2 * 5 + 4, 2), 1.0);  // outside the ring: untouched
}

}  // namespace
}  // namespace mimic
