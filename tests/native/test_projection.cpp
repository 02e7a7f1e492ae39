#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "fixtures.h"
#include "mimic/errors.h"
#include "mimic/projection.h"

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

TEST(Projection, RejectsByDistanceNormalAndBoundary) {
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

TEST(Projection, OrientationOfAReversedScan) {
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

// An n by n grid of unit squares (the head) and the same grid one unit above it (the scan).
struct GridUnderPlane {
  explicit GridUnderPlane(int n) {
    Points scan_v;
    Triangles scan_f;
    grid(n, scan_v, scan_f);
    scan_v.col(2).setConstant(1.0);
    scan = std::make_unique<TriangleBvh>(scan_v, scan_f);
    grid(n, head, faces);
  }
  std::unique_ptr<TriangleBvh> scan;
  Points head;
  Triangles faces;
};

TEST(Projection, SnapMovesAlongTheScanNormalAndFillsHoles) {
  GridUnderPlane g(6);
  Points& tv = g.head;
  tv.col(0) *= 0.99;  // slightly off in x: the snap must not slide them back
  const TriangleBvh& scan = *g.scan;
  const MeshTopology topo(tv.rows(), g.faces);
  Mask candidates = Mask::Constant(tv.rows(), true);
  candidates[3 * 7 + 3] = false;  // the centre takes no data
  RejectionOptions o;
  o.reject_boundary = false;
  const SnapResult s = snap_to_surface(tv, topo, scan, 1.0, o, candidates, 50);
  EXPECT_FALSE(s.matched[3 * 7 + 3]);
  EXPECT_LT((s.vertices.col(2).array() - 1.0).abs().maxCoeff(), 1e-9);  // the hole follows too
  EXPECT_LT((s.vertices.col(0) - tv.col(0)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(s.rejection.accepted.count(), tv.rows() - 1);
  EXPECT_THROW(snap_to_surface(tv, topo, scan, 1.0, o, Mask::Constant(3, true), 50), InvalidInput);
}

TEST(Projection, SnapDiffusionIsJacobiAveragingOverTheUnmatched) {
  // A 13 x 13 grid under a plane 1 above it; a 7 x 7 block of it takes no data. Three passes of
  // averaging reach three rings into the block; its centre stays where it was. The snap must
  // agree with plain Jacobi iteration over the whole mesh.
  GridUnderPlane g(12);
  const Points& tv = g.head;
  const TriangleBvh& scan = *g.scan;
  const MeshTopology topo(tv.rows(), g.faces);
  Mask candidates = Mask::Constant(tv.rows(), true);
  for (int r = 3; r < 10; ++r) {
    for (int c = 3; c < 10; ++c) candidates[13 * r + c] = false;
  }
  RejectionOptions o;
  o.reject_boundary = false;
  constexpr int kPasses = 3;
  const SnapResult s = snap_to_surface(tv, topo, scan, 1.0, o, candidates, kPasses);
  Eigen::VectorXd z = Eigen::VectorXd::Zero(tv.rows());
  for (Eigen::Index v = 0; v < tv.rows(); ++v) z[v] = candidates[v] ? 1.0 : 0.0;
  const auto& nb = topo.neighbour_indices();
  for (int pass = 0; pass < kPasses; ++pass) {
    Eigen::VectorXd next = z;
    for (Eigen::Index v = 0; v < tv.rows(); ++v) {
      if (candidates[v]) continue;
      double sum = 0.0;
      for (int j = topo.ring_begin(v); j < topo.ring_end(v); ++j)
        sum += z[nb[static_cast<size_t>(j)]];
      next[v] = sum / (topo.ring_end(v) - topo.ring_begin(v));
    }
    z = next;
  }
  EXPECT_LT((s.vertices.col(2) - z).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(s.vertices(13 * 6 + 6, 2), 0.0);  // four rings in: out of reach
  EXPECT_GT(s.vertices(13 * 6 + 3, 2), 0.1);  // the block's first ring
  EXPECT_EQ(s.matched.count(), tv.rows() - 49);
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
