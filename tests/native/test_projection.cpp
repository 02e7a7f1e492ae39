#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "fixtures.h"
#include "mimic/errors.h"
#include "mimic/projection.h"
#include "mimic/triangle_bvh.h"

namespace mimic {
namespace {

using namespace mimic::testing;

TEST(Projection, CylindricalProjectionKeepsHeightAndAngle) {
  Points v;
  Triangles f;
  cylinder(10.0, 20.0, 64, 8, v, f);
  const TriangleBvh scan(v, f);
  Points q(3, 3);
  q << 0.0, 5.0, 8.0, 6.0, 12.0, -6.0, 0.0, 7.0, 13.0;  // inside, inside, outside
  const SurfaceHits h =
      cylindrical_projection(scan, q, Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 1, 0));
  for (int i = 0; i < 3; ++i) {
    ASSERT_GE(h.triangle[i], 0) << i;
    EXPECT_NEAR(h.points(i, 1), q(i, 1), 1e-9) << i;  // same height
    const double angle = std::atan2(h.points(i, 0), h.points(i, 2));
    EXPECT_NEAR(angle, std::atan2(q(i, 0), q(i, 2)), 1e-9) << i;
    // On the polygonal cylinder: between the inscribed and the circumscribed radius.
    const double r = std::hypot(h.points(i, 0), h.points(i, 2));
    EXPECT_GT(r, 10.0 * std::cos(3.14159265358979 / 64) - 1e-9);
    EXPECT_LT(r, 10.0 + 1e-9);
  }
  EXPECT_NEAR(h.distance[0], 2.0, 0.02);
  EXPECT_NEAR(h.distance[2], 3.0, 0.02);
  Points on_axis(1, 3);
  on_axis << 0, 5, 0;
  EXPECT_EQ(cylindrical_projection(scan, on_axis, {0, 0, 0}, {0, 1, 0}).triangle[0], -1);
  EXPECT_THROW(cylindrical_projection(scan, q, {0, 0, 0}, {0, 0, 0}), InvalidInput);
}

TEST(Projection, ClosestPointsOfFlaggedVerticesOnly) {
  GridUnderPlane g(4);
  Mask which = Mask::Constant(g.head.rows(), false);
  which[0] = which[7] = true;
  Eigen::VectorXd hints = Eigen::VectorXd::Constant(g.head.rows(), 5.0);
  hints[7] = 0.5;  // a bound below the true distance (1): nothing is found within it
  const SurfaceHits h = closest_points_of(*g.scan, g.head, which, 10.0, hints);
  EXPECT_NEAR(h.distance[0], 1.0, 1e-12);
  EXPECT_TRUE(h.points.row(0).isApprox(Eigen::RowVector3d(0, 0, 1)));
  EXPECT_EQ(h.triangle[7], -1);
  for (Eigen::Index i = 1; i < g.head.rows(); ++i) {
    if (i != 7) EXPECT_EQ(h.triangle[i], -1) << i;
  }
  const SurfaceHits all = closest_points_of(*g.scan, g.head, Mask(), 10.0);
  EXPECT_NEAR(all.distance.maxCoeff(), 1.0, 1e-12);
  EXPECT_EQ((all.triangle.array() >= 0).count(), g.head.rows());
  EXPECT_THROW(closest_points_of(*g.scan, g.head, Mask::Constant(3, true), 10.0), InvalidInput);
  EXPECT_THROW(closest_points_of(*g.scan, g.head, which, 10.0, Eigen::VectorXd::Ones(3)),
               InvalidInput);
}

}  // namespace
}  // namespace mimic
