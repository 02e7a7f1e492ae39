#include <gtest/gtest.h>

#include <cmath>

#include "fixtures.h"
#include "mimic/errors.h"
#include "mimic/fold_repair.h"
#include "mimic/mesh_topology.h"
#include "mimic/normals.h"

namespace mimic {
namespace {

using namespace mimic::testing;

// An 8 by 8 grid whose row 5 lies a tenth of a unit above row 4 at rest: the triangles between
// them are slivers, as beside a mouth corner.
void sliver_sheet(Points& v, Triangles& f) {
  grid(8, v, f);
  for (int j = 0; j <= 8; ++j) v(5 * 9 + j, 1) = 4.1;
}

// The corners of the triangles of `moved` turned over against `rest`.
Mask corners_of_folds(const Points& rest, const Points& moved, const Triangles& f) {
  const Points rest_normals = face_normals(rest, f), moved_normals = face_normals(moved, f);
  Mask corners = Mask::Constant(rest.rows(), false);
  for (Eigen::Index k = 0; k < f.rows(); ++k) {
    if (rest_normals.row(k).dot(moved_normals.row(k)) > 0.0) continue;
    for (int c = 0; c < 3; ++c) corners[f(k, c)] = true;
  }
  return corners;
}

TEST(FoldRepair, CountsFlippedTriangles) {
  Points v;
  Triangles f;
  grid(2, v, f);
  EXPECT_EQ(count_flipped_triangles(v, v, f), 0);
  Points folded = v;
  folded.row(4) << 3.0, 3.0, 0.0;  // the centre pulled past the far corner: its fan folds over
  EXPECT_GT(count_flipped_triangles(v, folded, f), 0);
  Points mirrored = v;
  mirrored.col(0) *= -1.0;  // a mirror image turns every triangle over
  EXPECT_EQ(count_flipped_triangles(v, mirrored, f), f.rows());
}

TEST(FoldRepair, UnfoldRemovesAFold) {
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

TEST(FoldRepair, UnfoldKeepingMotionSmoothsAFoldOverWithTheMotionAroundIt) {
  Points v;
  Triangles f;
  grid(8, v, f);
  const MeshTopology t(v.rows(), f);
  // The sheet in motion: stretched along x, squeezed along y and tilted (no similarity makes
  // it), with one vertex dragged across its neighbours.
  Points motion = v;
  motion.col(0) = 1.6 * v.col(0);
  motion.col(1) = 0.8 * v.col(1);
  motion.col(2) = 0.2 * v.col(0) - 0.1 * v.col(1);
  const Eigen::Index centre = 4 * 9 + 4;
  Points moved = motion;
  moved.row(centre) << 12.0, 4.0, 0.0;
  ASSERT_GT(count_flipped_triangles(v, moved, f), 0);
  const UnfoldResult kept = unfold(moved, v, t, 4, true);
  EXPECT_EQ(kept.folded_after, 0);
  EXPECT_GT(kept.folded_before, 0);
  // A harmonic displacement reproduces the motion (linear) exactly where it was lost.
  EXPECT_LT((kept.vertices.row(centre) - motion.row(centre)).norm(), 1e-9);
  EXPECT_FALSE(kept.moved[0]);
  EXPECT_TRUE((kept.vertices.row(0) - moved.row(0)).isZero());
  // A copy of the reference at rest, fitted to the ring around the fold, cannot stretch.
  const UnfoldResult copied = unfold(moved, v, t);
  EXPECT_EQ(copied.folded_after, 0);
  EXPECT_GT((copied.vertices.row(centre) - motion.row(centre)).norm(), 0.1);
}

TEST(FoldRepair, UnfoldKeepingMotionTurnsASliverBackWithoutTouchingTheMotionAroundIt) {
  Points v;
  Triangles f;
  sliver_sheet(v, f);
  const MeshTopology t(v.rows(), f);
  // In motion the skin slides along x, most at the middle (a smile's corner pulled out) ...
  Points motion = v;
  for (Eigen::Index k = 0; k < v.rows(); ++k) {
    const double dx = v(k, 0) - 4.0, dy = v(k, 1) - 4.0;
    motion(k, 0) += 1.5 * std::exp(-(dx * dx + dy * dy) / 4.0);
  }
  ASSERT_EQ(count_flipped_triangles(v, motion, f), 0);
  // ... and one corner of the slivers crosses the row beside it.
  const Eigen::Index crossed = 5 * 9 + 4;
  Points moved = motion;
  moved(crossed, 1) -= 0.2;
  ASSERT_GT(count_flipped_triangles(v, moved, f), 0);
  const UnfoldResult kept = unfold(moved, v, t, 4, true);
  EXPECT_GT(kept.folded_before, 0);
  EXPECT_EQ(kept.folded_after, 0);
  // One corner of the folded slivers moves, by no more than a sliver's width plus the crossing,
  // and the motion everywhere else stays as it was, its peak included.
  ASSERT_EQ(kept.moved.count(), 1);
  Eigen::Index corner = 0;
  while (!kept.moved[corner]) ++corner;
  // The vertex that moved is a corner of a triangle that was folded.
  EXPECT_TRUE(corners_of_folds(v, moved, f)[corner]);
  EXPECT_LT((kept.vertices.row(corner) - moved.row(corner)).norm(), 0.3);
  Points rest_of_it = kept.vertices - moved;
  rest_of_it.row(corner).setZero();
  EXPECT_TRUE(rest_of_it.isZero());
  // The repair of a head from the generic template copies the rest shape in around the fold,
  // which takes the slide with it.
  const UnfoldResult copied = unfold(moved, v, t);
  EXPECT_EQ(copied.folded_after, 0);
  EXPECT_GT((copied.vertices - motion).rowwise().norm().maxCoeff(), 0.5);
}

TEST(FoldRepair, OpenFoldsSlidesOnlyTheFoldsCornersOverTheSurface) {
  Points v;
  Triangles f;
  sliver_sheet(v, f);
  const MeshTopology t(v.rows(), f);
  // In motion five corners of row 5 are pushed down past row 4, a crease the snap crossed.
  Points moved = v;
  for (int j = 2; j <= 6; ++j) moved(5 * 9 + j, 1) -= 0.8;
  const Mask on_a_fold = corners_of_folds(v, moved, f);
  const UnfoldResult opened = open_folds(moved, v, t);
  EXPECT_GT(opened.folded_before, 0);
  EXPECT_EQ(opened.folded_after, 0);
  EXPECT_EQ(count_flipped_triangles(v, opened.vertices, f), 0);
  const Eigen::VectorXd change = (opened.vertices - moved).rowwise().norm();
  for (Eigen::Index k = 0; k < v.rows(); ++k) {
    EXPECT_EQ(opened.moved[k], change[k] > 0.0) << k;
    // Only corners of the folds move, each by less than the push ...
    if (!on_a_fold[k]) EXPECT_EQ(change[k], 0.0) << k;
    EXPECT_LT(change[k], 0.8) << k;
    // ... and over the sheet, not off it.
    EXPECT_EQ(opened.vertices(k, 2), moved(k, 2)) << k;
  }
  EXPECT_GT(opened.moved.count(), 0);
  // A head without folds is returned as it is.
  const UnfoldResult untouched = open_folds(v, v, t);
  EXPECT_EQ(untouched.folded_before, 0);
  EXPECT_EQ(untouched.moved.count(), 0);
  EXPECT_TRUE(untouched.vertices == v);
  // So does the whole repair, in either mode.
  for (const bool keep_motion : {false, true}) {
    const UnfoldResult as_it_was = unfold(v, v, t, 4, keep_motion);
    EXPECT_EQ(as_it_was.folded_before, 0);
    EXPECT_EQ(as_it_was.folded_after, 0);
    EXPECT_EQ(as_it_was.moved.count(), 0);
    EXPECT_TRUE(as_it_was.vertices == v);
  }
  EXPECT_THROW(open_folds(moved, v, t, 0), InvalidInput);
  Points broken = moved;
  broken(3, 1) = std::nan("");
  EXPECT_THROW(open_folds(broken, v, t), InvalidInput);
  EXPECT_THROW(open_folds(moved, v.topRows(9), t), InvalidInput);
}

TEST(FoldRepair, KeepUnfoldedAtFoldsGoesBackOnlyAroundTheFold) {
  Points v;
  Triangles f;
  grid(8, v, f);
  const MeshTopology t(v.rows(), f);
  const Points before = v;
  Points after = v;
  after.col(2).setConstant(0.5);          // the snap lifted everything ...
  after.row(4 * 9 + 4) << 5.5, 5.5, 0.5;  // ... and dragged the centre across its ring
  ASSERT_GT(count_flipped_triangles(v, after, f), 0);
  const Points kept = keep_unfolded_at_folds(before, after, v, t);
  EXPECT_EQ(count_flipped_triangles(v, kept, f), 0);
  EXPECT_TRUE((kept.row(4 * 9 + 4) - before.row(4 * 9 + 4)).isZero());  // back on the fold
  EXPECT_TRUE((kept.row(0) - after.row(0)).isZero());                   // far away: snapped
  // In between, a fade: the fold's direct neighbour is mostly back, not a step.
  EXPECT_GT(kept(4 * 9 + 3, 2), 0.0);
  EXPECT_LT(kept(4 * 9 + 3, 2), 0.5);
  // Nothing folded: nothing changes.
  after.row(4 * 9 + 4) = before.row(4 * 9 + 4) + Eigen::RowVector3d(0, 0, 0.5);
  EXPECT_TRUE(keep_unfolded_at_folds(before, after, v, t).isApprox(after));
  EXPECT_THROW(keep_unfolded_at_folds(before.topRows(5), after, v, t), InvalidInput);
  EXPECT_THROW(keep_unfolded_at_folds(before, after, v, t, 0), InvalidInput);
}

}  // namespace
}  // namespace mimic
