#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "fixtures.h"
#include "mimic/errors.h"
#include "mimic/mesh_topology.h"
#include "mimic/region_distance.h"

namespace mimic {
namespace {

using namespace mimic::testing;

TEST(RegionDistance, DistanceFromARegionAlongTheEdges) {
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

TEST(RegionDistance, RingsFromARegion) {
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

}  // namespace
}  // namespace mimic
