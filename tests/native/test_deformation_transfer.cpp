#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "fixtures.h"
#include "mimic/deformation_transfer.h"
#include "mimic/errors.h"

namespace mimic {
namespace {

using namespace mimic::testing;

TEST(DeformationTransfer, DeformationTransferOfNothingAndOfAStretch) {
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

TEST(DeformationTransfer, TheMotionTermMovesTheTransferTowardTheSourceOffsets) {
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
