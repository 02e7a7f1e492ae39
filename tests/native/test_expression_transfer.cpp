#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "fixtures.h"
#include "mimic/errors.h"
#include "mimic/expression_transfer.h"

namespace mimic {
namespace {

using namespace mimic::testing;

Points moved(const Points& v, const Eigen::Matrix3d& r, const Eigen::RowVector3d& t) {
  return (v * r.transpose()).rowwise() + t;
}

TEST(ExpressionTransfer, AlignOnRegionRecoversAPose) {
  Points v;
  Triangles f;
  grid(6, v, f);
  for (Eigen::Index i = 0; i < v.rows(); ++i) v(i, 2) = 0.1 * v(i, 0) * v(i, 1);
  const Eigen::Matrix3d r = rotation({0.3, 1.0, -0.2}, 0.4);
  const Points pose = moved(v, r, {1.0, -2.0, 3.0});
  Mask region = Mask::Constant(v.rows(), true);
  const SimilarityTransform t = align_on_region(pose, v, region);
  EXPECT_LT((t.apply(pose) - v).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_DOUBLE_EQ(t.scale, 1.0);
  region.setConstant(false);
  EXPECT_THROW(align_on_region(pose, v, region), InvalidInput);
}

TEST(ExpressionTransfer, StabilisedMotionIgnoresPoseAndAMovingPart) {
  Points v;
  Triangles f;
  grid(8, v, f);
  for (Eigen::Index i = 0; i < v.rows(); ++i) v(i, 2) = 0.05 * (v(i, 0) - 4) * (v(i, 1) - 4);
  Points expression = v;
  Mask moving = Mask::Constant(v.rows(), false);
  for (Eigen::Index i = 0; i < v.rows(); ++i) {
    if (v(i, 0) >= 6 && v(i, 1) >= 6) {  // a "mouth" in one corner
      expression(i, 2) += 1.5;
      moving[i] = true;
    }
  }
  const Eigen::Matrix3d r = rotation({1.0, 0.2, 0.1}, 0.3);
  const Points posed = moved(expression, r, {4.0, 0.0, -1.0});
  // The stabilisation region includes the moving corner: the robust fit gives it no weight.
  const MotionVectors mv = motion_vectors(v, posed, Mask::Constant(v.rows(), true));
  for (Eigen::Index i = 0; i < v.rows(); ++i) {
    const double want = moving[i] ? 1.5 : 0.0;
    EXPECT_NEAR(mv.vectors.row(i).norm(), want, 1e-6) << i;
  }
  const MotionVectors raw = motion_vectors(v, posed, Mask(), false);
  EXPECT_GT(raw.vectors.rowwise().norm().minCoeff(), 1.0);  // unstabilised: pose is "motion"
}

TEST(ExpressionTransfer, ThesisCloneScalesByTheBoxes) {
  Points v;
  Triangles f;
  grid(4, v, f);
  const MeshTopology topo(v.rows(), f);
  Points target = v;
  target.col(0) *= 2.0;  // twice as wide
  target.col(2).setConstant(0.0);
  Points source = v;
  source.col(2) = 0.25 * v.col(0);  // the source's box is 4 by 4 by 1
  Points motion = Points::Zero(v.rows(), 3);
  motion.col(0).setConstant(0.5);
  motion.col(2).setConstant(0.1);
  // With no smoothing: x motion doubles (box 8 vs 4); the target is flat in z (box 0 vs 1).
  const Points out = clone_thesis(target, motion, source, topo, 1.0, 0.0);
  EXPECT_LT(((out.col(0) - target.col(0)).array() - 1.0).abs().maxCoeff(), 1e-12);
  EXPECT_NEAR((out.col(2) - target.col(2)).cwiseAbs().maxCoeff(), 0.0, 1e-12);
  const Points half = clone_thesis(target, motion, source, topo, 0.5, 0.0);
  EXPECT_NEAR((half.col(0) - target.col(0)).mean(), 0.5, 1e-12);
  EXPECT_THROW(clone_thesis(target, motion, source, topo, std::nan(""), 0.5), InvalidInput);
}

TEST(ExpressionTransfer, DeformationTransferOfNothingAndOfAStretch) {
  Points v;
  Triangles f;
  cylinder(5.0, 10.0, 24, 6, v, f);
  Mask anchors = Mask::Constant(v.rows(), false);
  for (Eigen::Index i = 0; i < 24; ++i) anchors[i] = true;  // the bottom ring
  const DeformationTransfer dt(v, f, anchors, 1.0);
  EXPECT_LT((dt.transfer(v, v) - v).cwiseAbs().maxCoeff(), 1e-9);  // no expression, no change
  // The source stretches upward by 20% above its bottom ring; the same target follows exactly.
  Points stretched = v;
  stretched.col(1) *= 1.2;
  EXPECT_LT((dt.transfer(v, stretched) - stretched).cwiseAbs().maxCoeff(), 1e-6);
  // Half the intensity: half the stretch (the deformation gradients blend linearly).
  Points half = v;
  half.col(1) *= 1.1;
  EXPECT_LT((dt.transfer(v, stretched, 0.5) - half).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_THROW(dt.transfer(v.topRows(10), stretched), InvalidInput);
  EXPECT_THROW(dt.transfer(v, stretched, std::numeric_limits<double>::infinity()), InvalidInput);
  EXPECT_THROW(DeformationTransfer(v, f, Mask::Constant(v.rows(), false)), InvalidInput);
}

TEST(ExpressionTransfer, TheMotionTermMovesTheTransferTowardTheSourceOffsets) {
  Points v;
  Triangles f;
  cylinder(5.0, 10.0, 24, 6, v, f);
  Mask anchors = Mask::Constant(v.rows(), false);
  for (Eigen::Index i = 0; i < 24; ++i) anchors[i] = true;
  Points target = v;
  target.col(1) *= 2.0;  // a target twice as tall
  Points stretched = v;
  stretched.col(1) *= 1.2;
  // Gradients alone: the target stretches by 20% of its own height.
  const Eigen::VectorXd own = 0.2 * target.col(1);
  const Points dt0 = DeformationTransfer(target, f, anchors, 1.0, 0.0).transfer(v, stretched);
  EXPECT_LT((dt0.col(1) - target.col(1) - own).cwiseAbs().maxCoeff(), 1e-6);
  // A dominant motion term: the source's offsets as they are (20% of the source's height).
  const Eigen::VectorXd offsets = stretched.col(1) - v.col(1);
  const Points dt1 = DeformationTransfer(target, f, anchors, 1.0, 1e6).transfer(v, stretched);
  EXPECT_LT((dt1.col(1) - target.col(1) - offsets).cwiseAbs().maxCoeff(), 1e-3);
  // Between the two, and still linear in the intensity.
  const DeformationTransfer mid(target, f, anchors, 1.0, 0.1);
  const Eigen::VectorXd d = mid.transfer(v, stretched).col(1) - target.col(1);
  const Eigen::Index top = v.rows() - 1;
  EXPECT_GT(d[top], offsets[top] + 0.01);
  EXPECT_LT(d[top], own[top] - 0.01);
  const Eigen::VectorXd half = mid.transfer(v, stretched, 0.5).col(1) - target.col(1);
  EXPECT_LT((half - 0.5 * d).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_THROW(DeformationTransfer(target, f, anchors, 1.0, -1.0), InvalidInput);
  EXPECT_THROW(DeformationTransfer(target, f, anchors, 1.0, std::nan("")), InvalidInput);
}

}  // namespace
}  // namespace mimic
