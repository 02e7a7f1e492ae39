#include <gtest/gtest.h>

#include <cmath>

#include "fixtures.h"
#include "mimic/distance_point_triangle.h"
#include "mimic/errors.h"

namespace mimic {
namespace {

using namespace mimic::testing;

TEST(DistancePointTriangle, EveryVoronoiRegion) {
  const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  EXPECT_TRUE(closest_point_on_triangle({-1, -1, 3}, a, b, c).isApprox(Eigen::Vector3d(1, 0, 0)));
  EXPECT_TRUE(closest_point_on_triangle({2, -1, 0}, a, b, c).isApprox(Eigen::Vector3d(0, 1, 0)));
  const Eigen::Vector3d e = closest_point_on_triangle({0.5, -2, 1}, a, b, c);  // edge a-b
  EXPECT_DOUBLE_EQ(e[2], 0.0);
  EXPECT_NEAR(e[1], 0.5, 1e-15);
  const Eigen::Vector3d in = closest_point_on_triangle({0.2, 0.3, -4}, a, b, c);
  EXPECT_TRUE(in.isApprox(Eigen::Vector3d(0.5, 0.2, 0.3)));
  const Eigen::Vector3d hyp = closest_point_on_triangle({1, 1, 0}, a, b, c);  // edge b-c
  EXPECT_DOUBLE_EQ(hyp[0], 0.0);
  EXPECT_NEAR(hyp[1], 0.5, 1e-15);
}

// A triangle with no area is its edges (the regions' divisions would be 0 / 0).
TEST(DistancePointTriangle, TrianglesWithNoArea) {
  const Eigen::Vector3d a(0, 0, 0), c(2, 2, 0);
  const Eigen::Vector3d twice = closest_point_on_triangle({0.5, 0.0, 3.0}, a, a, c);
  ASSERT_TRUE(twice.allFinite());
  EXPECT_NEAR(twice.sum(), 1.0, 1e-15);
  EXPECT_NEAR(twice[2], 0.125, 1e-15);  // (0.25, 0.25, 0): an eighth of the way along a-c
  const Eigen::Vector3d line = closest_point_on_triangle({3.0, 1.0, 0.0}, a, {1, 1, 0}, c);
  EXPECT_TRUE(line.isApprox(Eigen::Vector3d(0.0, 0.0, 1.0)));  // past c
  const Eigen::Vector3d point = closest_point_on_triangle({1.0, 0.0, 0.0}, c, c, c);
  EXPECT_DOUBLE_EQ(point.sum(), 1.0);
}

}  // namespace
}  // namespace mimic
