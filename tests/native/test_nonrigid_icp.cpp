#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "fixtures.h"
#include "mimic/errors.h"
#include "mimic/nonrigid_icp.h"

namespace mimic {
namespace {

using namespace mimic::testing;

TEST(NonrigidIcp, FollowsAScanAndFillsItsHole) {
  Points tv, sv;
  Triangles tf, sf;
  grid(10, tv, tf);
  grid(10, sv, sf);
  // The scan: the grid bent into a gentle bump, 1.5 above the template, with a hole in the
  // middle (the triangles of four squares removed).
  for (Eigen::Index i = 0; i < sv.rows(); ++i) {
    const double dx = sv(i, 0) - 5.0, dy = sv(i, 1) - 5.0;
    sv(i, 2) = 1.5 + 0.8 * std::exp(-(dx * dx + dy * dy) / 8.0);
  }
  Triangles holed(sf.rows() - 8, 3);
  for (Eigen::Index k = 0, out = 0; k < sf.rows(); ++k) {
    const int square = static_cast<int>(k / 2), i = square / 10, j = square % 10;
    if ((i == 4 || i == 5) && (j == 4 || j == 5)) continue;
    holed.row(out++) = sf.row(k);
  }
  const TriangleBvh scan(sv, holed);
  NonrigidIcp icp(tv.rows(), tf);
  NonrigidIcpOptions o;
  o.stiffness = {10.0, 3.0, 1.0, 0.3};
  // Matches on the rim of the hole (and of the grid) are rejected; those vertices follow.
  const NonrigidIcpResult r = icp.fit(tv, Points(), scan, LandmarkConstraints{}, Mask(), o);
  EXPECT_EQ(r.iterations.size(), 4u * static_cast<size_t>(o.iterations_per_stage));
  // Away from the hole (and its rejected rim) the fit is on the scan, up to the stiffness.
  std::vector<double> error;
  for (Eigen::Index i = 0; i < tv.rows(); ++i) {
    const double dx = tv(i, 0) - 5.0, dy = tv(i, 1) - 5.0;
    if (std::abs(dx) <= 1.0 && std::abs(dy) <= 1.0) continue;
    error.push_back(
        std::abs(r.vertices(i, 2) - (1.5 + 0.8 * std::exp(-(dx * dx + dy * dy) / 8.0))));
  }
  EXPECT_LT(*std::max_element(error.begin(), error.end()), 0.1);
  // The hole is bridged smoothly over the crest: above its rim, below the true peak (2.3).
  const double centre = r.vertices(5 * 11 + 5, 2), rim = r.vertices(5 * 11 + 7, 2);
  EXPECT_GT(centre, rim);
  EXPECT_LT(centre, 2.3);
  EXPECT_FALSE(r.matched[5 * 11 + 5]);  // in the hole
  EXPECT_EQ(r.folded, 0);
}

TEST(NonrigidIcp, LandmarksPullAlongTheSurface) {
  Points tv;
  Triangles tf;
  grid(10, tv, tf);
  const TriangleBvh scan(tv, tf);  // the scan is the template itself: only landmarks move it
  NonrigidIcp icp(tv.rows(), tf);
  LandmarkConstraints lm;
  lm.corners = Eigen::MatrixXi::Constant(1, 3, 5 * 11 + 5);
  lm.weights = Points(1, 3);
  lm.weights << 1.0, 0.0, 0.0;
  lm.targets = Points(1, 3);
  lm.targets << 6.0, 5.0, 0.0;  // one unit along +x, in the surface
  NonrigidIcpOptions o;
  o.stiffness = {1.0};
  o.landmark_weight = 100.0;
  o.rejection.reject_boundary = false;
  const NonrigidIcpResult r = icp.fit(tv, Points(), scan, lm, Mask(), o);
  EXPECT_NEAR(r.vertices(5 * 11 + 5, 0), 6.0, 0.15);
  EXPECT_LT(r.vertices.col(2).cwiseAbs().maxCoeff(), 1e-6);  // it slid, it did not lift
  EXPECT_GT(r.vertices(5 * 11 + 7, 0), 7.0);                 // neighbours follow smoothly
}

TEST(NonrigidIcp, RefusesBadInput) {
  Points tv;
  Triangles tf;
  grid(2, tv, tf);
  const TriangleBvh scan(tv, tf);
  NonrigidIcp icp(tv.rows(), tf);
  NonrigidIcpOptions o;
  EXPECT_THROW(icp.fit(tv.topRows(5), Points(), scan, {}, Mask(), o), InvalidInput);
  o.stiffness.clear();
  EXPECT_THROW(icp.fit(tv, Points(), scan, {}, Mask(), o), InvalidInput);
  o = NonrigidIcpOptions();
  LandmarkConstraints bad;
  bad.corners = Eigen::MatrixXi::Constant(1, 3, 99);
  bad.weights = Points::Ones(1, 3) / 3.0;
  bad.targets = Points::Zero(1, 3);
  EXPECT_THROW(icp.fit(tv, Points(), scan, bad, Mask(), o), InvalidInput);
}

}  // namespace
}  // namespace mimic
