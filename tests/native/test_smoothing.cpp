#include <gtest/gtest.h>

#include <cmath>

#include "fixtures.h"
#include "mimic/errors.h"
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

TEST(Smoothing, UnfoldRemovesAFold) {
  Points v;
  Triangles f;
  grid(6, v, f);
  const MeshTopology t(v.rows(), f);
  Points moved = v;
  moved.col(2) = 0.1 * v.col(0);          // a gentle tilt ...
  moved.row(3 * 7 + 3) << 5.5, 4.5, 0.3;  // ... and one vertex dragged across its neighbours
  const UnfoldResult u = unfold(moved, v, t);
  EXPECT_GT(u.folded_before, 0);
  EXPECT_EQ(u.folded_after, 0);
  EXPECT_EQ(count_flipped_triangles(v, u.vertices, f), 0);
  EXPECT_LT(u.moved.count(), v.rows() / 2);  // only around the fold
  EXPECT_FALSE(u.moved[0]);
  EXPECT_TRUE((u.vertices.row(0) - moved.row(0)).isZero());
}

TEST(Smoothing, KeepUnfoldedAtFoldsGoesBackOnlyAroundTheFold) {
  Points v;
  Triangles f;
  grid(8, v, f);
  const MeshTopology t(v.rows(), f);
  const Points before = v;
  Points after = v;
  after.col(2).setConstant(0.5);                 // the snap lifted everything ...
  after.row(4 * 9 + 4) << 5.5, 5.5, 0.5;         // ... and dragged the centre across its ring
  ASSERT_GT(count_flipped_triangles(v, after, f), 0);
  const Points kept = keep_unfolded_at_folds(before, after, v, t);
  EXPECT_EQ(count_flipped_triangles(v, kept, f), 0);
  EXPECT_TRUE((kept.row(4 * 9 + 4) - before.row(4 * 9 + 4)).isZero());  // back on the fold
  EXPECT_TRUE((kept.row(0) - after.row(0)).isZero());                    // far away: snapped
  // In between, a fade: the fold's direct neighbour is mostly back, not a step.
  EXPECT_GT(kept(4 * 9 + 3, 2), 0.0);
  EXPECT_LT(kept(4 * 9 + 3, 2), 0.5);
  // Nothing folded: nothing changes.
  after.row(4 * 9 + 4) = before.row(4 * 9 + 4) + Eigen::RowVector3d(0, 0, 0.5);
  EXPECT_TRUE(keep_unfolded_at_folds(before, after, v, t).isApprox(after));
  EXPECT_THROW(keep_unfolded_at_folds(before.topRows(5), after, v, t), InvalidInput);
  EXPECT_THROW(keep_unfolded_at_folds(before, after, v, t, 0), InvalidInput);
}

TEST(Smoothing, HarmonicExtensionInterpolatesTheBandAndIsAProjection) {
  Points v;
  Triangles f;
  cylinder(5.0, 10.0, 24, 6, v, f);  // rows of 24 vertices from y = 0 up
  const MeshTopology t(v.rows(), f);
  const Eigen::Index rows = v.rows() / 24, top = rows - 1;
  ASSERT_EQ(rows * 24, v.rows());
  // Given on the bottom row (1 and 2) and the top row (0); the band is everything between.
  Mask band = Mask::Constant(v.rows(), true);
  Eigen::MatrixXd values = Eigen::MatrixXd::Constant(v.rows(), 2, 99.0);  // band values: ignored
  for (Eigen::Index k = 0; k < 24; ++k) {
    band[k] = band[top * 24 + k] = false;
    values.row(k) << 1.0, 2.0;
    values.row(top * 24 + k) << 0.0, 0.0;
  }
  const HarmonicExtension ext(t, band);
  const Eigen::MatrixXd out = ext.apply(values);
  // Each vertex has two neighbours above and two below: harmonic is linear from row to row.
  for (Eigen::Index i = 0; i < v.rows(); ++i) {
    const double expected = 1.0 - static_cast<double>(i / 24) / static_cast<double>(top);
    EXPECT_NEAR(out(i, 0), expected, 1e-9) << i;
    EXPECT_NEAR(out(i, 1), 2.0 * expected, 1e-9) << i;
  }
  EXPECT_LT((ext.apply(out) - out).cwiseAbs().maxCoeff(), 1e-12);  // a projection
  // A band that is everything has nothing to interpolate from.
  EXPECT_THROW(HarmonicExtension(t, Mask::Constant(v.rows(), true)), InvalidInput);
  EXPECT_THROW(ext.apply(values.topRows(3)), InvalidInput);
}

}  // namespace
}  // namespace mimic
