#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "fixtures.h"
#include "mimic/errors.h"
#include "mimic/match_rejection.h"
#include "mimic/normals.h"
#include "mimic/projection.h"
#include "mimic/triangle_bvh.h"

namespace mimic {
namespace {

using namespace mimic::testing;

TEST(MatchRejection, RejectsByDistanceNormalAndBoundary) {
  Points v;
  Triangles f;
  grid(4, v, f);
  const TriangleBvh scan(v, f);
  Points q(4, 3), n(4, 3);
  q << 1.5, 1.5, 0.5, 1.5, 2.5, 9.0, 2.5, 2.5, 0.5, 7.0, 2.0, 0.5;
  n << 0, 0, 1, 0, 0, 1, 1, 0, 0, 0, 0, 1;  // the third vertex's normal is sideways
  const SurfaceHits h = scan.closest_points(q);
  RejectionOptions o;
  o.max_distance = 5.0;
  o.max_normal_angle_deg = 60.0;
  const MatchRejection r = reject_matches(h, n, 1.0, o);
  EXPECT_TRUE(r.accepted[0]);
  EXPECT_FALSE(r.accepted[1]);
  EXPECT_FALSE(r.accepted[2]);
  EXPECT_FALSE(r.accepted[3]);
  EXPECT_EQ(r.too_far, 1);
  EXPECT_EQ(r.normals_disagree, 1);
  EXPECT_EQ(r.on_boundary, 1);
  Mask only_first = Mask::Constant(4, false);
  only_first[0] = true;
  EXPECT_EQ(reject_matches(h, n, 1.0, o, only_first).accepted.count(), 1);
}

TEST(MatchRejection, OrientationOfAReversedScan) {
  Points v;
  Triangles f;
  grid(4, v, f);
  Triangles reversed = f;
  reversed.col(1).swap(reversed.col(2));
  Points q(3, 3), n(3, 3);
  q << 1.2, 1.3, 0.2, 2.5, 2.5, 0.1, 3.1, 0.4, -0.3;
  n.setZero();
  n.col(2).setOnes();
  EXPECT_EQ(scan_orientation(TriangleBvh(v, f).closest_points(q), n, 1.0), 1.0);
  const TriangleBvh back(v, reversed);
  EXPECT_EQ(scan_orientation(back.closest_points(q), n, 1.0), -1.0);
  // Reversed, the normals disagree unless the orientation is applied.
  RejectionOptions o;
  o.max_normal_angle_deg = 60.0;
  EXPECT_EQ(reject_matches(back.closest_points(q), n, 1.0, o).accepted.count(), 0);
  EXPECT_EQ(reject_matches(back.closest_points(q), n, -1.0, o).accepted.count(), 3);
}

}  // namespace
}  // namespace mimic
