#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "fixtures.h"
#include "mimic/errors.h"
#include "mimic/motion_vectors.h"

namespace mimic {
namespace {

using namespace mimic::testing;

Points moved(const Points& v, const Eigen::Matrix3d& r, const Eigen::RowVector3d& t) {
  return (v * r.transpose()).rowwise() + t;
}

TEST(MotionVectors, AlignOnRegionRecoversAPose) {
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

TEST(MotionVectors, StabilisedMotionIgnoresPoseAndAMovingPart) {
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

}  // namespace
}  // namespace mimic
