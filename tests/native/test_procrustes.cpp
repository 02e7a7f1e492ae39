#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>

#include "fixtures.h"
#include "mimic/errors.h"
#include "mimic/procrustes.h"
#include "refusals.h"

namespace mimic {
namespace {

using testing::irregular_points;
using testing::rotation;

SimilarityTransform known() {
  SimilarityTransform t;
  t.scale = 1.7;
  t.rotation = rotation({1.0, -2.0, 0.5}, 0.8);
  t.translation = {10.0, -4.0, 2.5};
  return t;
}

TEST(Procrustes, RecoversAKnownSimilarityExactly) {
  const Points a = irregular_points();
  const Points b = known().apply(a);
  const ProcrustesResult r = procrustes(a, b);
  EXPECT_NEAR(r.transform.scale, 1.7, 1e-12);
  EXPECT_TRUE(r.transform.rotation.isApprox(known().rotation, 1e-12));
  EXPECT_TRUE(r.transform.translation.isApprox(known().translation, 1e-12));
  EXPECT_LT(r.residuals.maxCoeff(), 1e-10);
  EXPECT_FALSE(r.reflected);
}

TEST(Procrustes, RigidFitKeepsUnitScale) {
  const Points a = irregular_points();
  const Points b = known().apply(a);
  const ProcrustesResult r = procrustes(a, b, Eigen::VectorXd(), {false, false});
  EXPECT_DOUBLE_EQ(r.transform.scale, 1.0);
  EXPECT_NEAR(r.transform.rotation.determinant(), 1.0, 1e-12);
}

TEST(Procrustes, ZeroWeightIgnoresACorruptedPair) {
  const Points a = irregular_points();
  Points b = known().apply(a);
  b.row(3) += Eigen::RowVector3d(50, -20, 7);
  Eigen::VectorXd w = Eigen::VectorXd::Ones(a.rows());
  w[3] = 0.0;
  const ProcrustesResult r = procrustes(a, b, w);
  EXPECT_NEAR(r.transform.scale, 1.7, 1e-12);
  EXPECT_NEAR(r.residuals[3], std::sqrt(50.0 * 50 + 20 * 20 + 7 * 7), 1e-9);
}

TEST(Procrustes, ReflectionOnlyWhenAsked) {
  const Points a = irregular_points();
  Points b = a;
  b.col(0) *= -1.0;  // a mirror image
  const ProcrustesResult proper = procrustes(a, b);
  EXPECT_NEAR(proper.transform.rotation.determinant(), 1.0, 1e-12);
  EXPECT_GT(proper.rms, 1.0);
  const ProcrustesResult mirrored = procrustes(a, b, Eigen::VectorXd(), {true, true});
  EXPECT_TRUE(mirrored.reflected);
  EXPECT_NEAR(mirrored.transform.rotation.determinant(), -1.0, 1e-12);
  EXPECT_LT(mirrored.residuals.maxCoeff(), 1e-10);
}

TEST(Procrustes, InverseUndoes) {
  const SimilarityTransform t = known();
  const Points a = irregular_points();
  EXPECT_TRUE(t.inverse().apply(t.apply(a)).isApprox(a, 1e-12));
  EXPECT_TRUE((t.matrix() * t.inverse().matrix()).isIdentity(1e-12));
}

TEST(Procrustes, RefusesBadInput) {
  const Points a = irregular_points();
  EXPECT_THROW(procrustes(a.topRows(2), a.topRows(2)), InvalidInput);
  EXPECT_THROW(procrustes(a, a.topRows(5)), InvalidInput);
  Points line(4, 3);
  line << 0, 0, 0, 1, 1, 1, 2, 2, 2, 5, 5, 5;
  EXPECT_THROW(procrustes(line, line), InvalidInput);
  Points nan = a;
  nan(2, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(procrustes(nan, a), InvalidInput);
  Eigen::VectorXd w = Eigen::VectorXd::Ones(a.rows());
  w[0] = -1.0;
  EXPECT_THROW(procrustes(a, a, w), InvalidInput);
  // (This one used to pass when nothing was thrown.)
  testing::expect_refused([&] { procrustes(a.topRows(2), a.topRows(2)); }, {"at least 3"});
}

TEST(RobustProcrustes, NamesTheMisplacedPairAndIgnoresIt) {
  const Points a = irregular_points();
  Points b = known().apply(a);
  // Small, uneven noise on every pair, one pair far off.
  for (Eigen::Index i = 0; i < b.rows(); ++i) b(i, i % 3) += 0.3 * ((i % 2) ? 1.0 : -1.0);
  b.row(5) += Eigen::RowVector3d(30, 0, 0);
  RobustProcrustesOptions o;
  o.min_outlier_distance = 5.0;
  const RobustProcrustesResult r = robust_procrustes(a, b, Eigen::VectorXd(), o);
  ASSERT_EQ(r.outliers.size(), 1u);
  EXPECT_EQ(r.outliers[0], 5);
  EXPECT_EQ(r.weights[5], 0.0);
  EXPECT_NEAR(r.transform.scale, 1.7, 0.02);
  EXPECT_GT(r.residuals[5], 25.0);
  const ProcrustesResult plain = procrustes(a, b);
  EXPECT_LT((r.transform.translation - known().translation).norm(),
            (plain.transform.translation - known().translation).norm());
}

TEST(RobustProcrustes, CleanDataHasNoOutliers) {
  const Points a = irregular_points();
  Points b = known().apply(a);
  for (Eigen::Index i = 0; i < b.rows(); ++i) b(i, (i + 1) % 3) += 0.2 * ((i % 3) - 1.0);
  const RobustProcrustesResult r = robust_procrustes(a, b);
  EXPECT_TRUE(r.outliers.empty());
  EXPECT_NEAR(r.transform.scale, 1.7, 0.01);
}

}  // namespace
}  // namespace mimic
