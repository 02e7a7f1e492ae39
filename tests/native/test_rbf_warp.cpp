#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "fixtures.h"
#include "mimic/errors.h"
#include "mimic/rbf_warp.h"
#include "refusals.h"

namespace mimic {
namespace {

using testing::irregular_points;

Points bumps(const Points& c) {
  Points d(c.rows(), 3);
  for (Eigen::Index i = 0; i < c.rows(); ++i) {
    d.row(i) << std::sin(0.1 * c(i, 0)), 0.5 * std::cos(0.07 * c(i, 1)), 0.02 * c(i, 2);
  }
  return d;
}

TEST(RbfKernel, ThesisKernelValues) {
  // sqrt(log10(r² + 1)): r = 3 gives sqrt(log10 10) = 1, r = 0 gives 0.
  EXPECT_DOUBLE_EQ(rbf_kernel_value(RbfKernel::Thesis, 3.0, 1.0), 1.0);
  EXPECT_DOUBLE_EQ(rbf_kernel_value(RbfKernel::Thesis, 0.0, 1.0), 0.0);
  EXPECT_DOUBLE_EQ(rbf_kernel_value(RbfKernel::Thesis, 30.0, 10.0), 1.0);
  EXPECT_DOUBLE_EQ(rbf_kernel_value(RbfKernel::ThinPlate, std::exp(1.0), 1.0), std::exp(2.0));
  EXPECT_DOUBLE_EQ(rbf_kernel_value(RbfKernel::ThinPlate, 0.0, 1.0), 0.0);
  EXPECT_DOUBLE_EQ(rbf_kernel_value(RbfKernel::Biharmonic, 4.0, 2.0), 2.0);
  EXPECT_DOUBLE_EQ(rbf_kernel_value(RbfKernel::Gaussian, 2.0, 2.0), std::exp(-1.0));
}

TEST(RbfKernel, NamesRoundTripAndUnknownNamesAreListed) {
  for (const auto& name : rbf_kernel_names()) {
    EXPECT_EQ(rbf_kernel_name(rbf_kernel_from_name(name)), name);
  }
  testing::expect_refused([] { rbf_kernel_from_name("cubic"); }, {"'cubic'", "thin_plate"});
}

TEST(RbfWarp, InterpolatesAtTheCentresForEveryKernel) {
  const Points c = irregular_points();
  const Points d = bumps(c);
  for (const auto& name : rbf_kernel_names()) {
    RbfOptions o;
    o.kernel = rbf_kernel_from_name(name);
    o.length_scale = 30.0;
    const RbfWarp warp(c, d, o);
    EXPECT_LT((warp.displacement(c) - d).cwiseAbs().maxCoeff(), 1e-9) << name;
    EXPECT_LT((warp.apply(c) - (c + d)).cwiseAbs().maxCoeff(), 1e-9) << name;
  }
}

TEST(RbfWarp, ReproducesAnAffineFieldEverywhere) {
  const Points c = irregular_points();
  Eigen::Matrix3d a;
  a << 0.1, -0.2, 0.05, 0.0, 0.3, -0.1, 0.2, 0.1, -0.05;
  const Eigen::RowVector3d b(1.0, -2.0, 0.5);
  const Points d = (c * a.transpose()).rowwise() + b;
  const RbfWarp warp(c, d, {RbfKernel::Thesis, 1.0, 0.0});
  EXPECT_LT(warp.weights().cwiseAbs().maxCoeff(), 1e-10);
  Points far(2, 3);
  far << 100, -80, 60, -3, 7, 200;
  const Points expected = (far * a.transpose()).rowwise() + b;
  EXPECT_LT((warp.displacement(far) - expected).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(RbfWarp, RegularizationSmoothsInsteadOfInterpolating) {
  const Points c = irregular_points();
  Points d = Points::Zero(c.rows(), 3);
  d(2, 1) = 5.0;  // one noisy centre
  for (const auto& name : rbf_kernel_names()) {
    const RbfKernel k = rbf_kernel_from_name(name);
    const RbfWarp exact(c, d, {k, 30.0, 0.0});
    EXPECT_NEAR(exact.displacement(c.row(2))(0, 1), 5.0, 1e-9) << name;
    // More smoothing pulls the noisy centre monotonically toward the affine least-squares fit.
    double previous = 5.0;
    for (double lambda : {0.01, 0.1, 1.0, 10.0, 1e3}) {
      const double pulled = RbfWarp(c, d, {k, 30.0, lambda}).displacement(c.row(2))(0, 1);
      EXPECT_LT(pulled, previous + 1e-9) << name << " lambda " << lambda;
      EXPECT_GT(pulled, 0.0) << name << " lambda " << lambda;
      previous = pulled;
    }
    // ... whose value at that centre is that of the affine least-squares fit.
    Eigen::MatrixXd p(c.rows(), 4);
    p << Eigen::VectorXd::Ones(c.rows()), c;
    const Eigen::VectorXd a = p.colPivHouseholderQr().solve(d.col(1));
    const double affine = (p.row(2) * a)(0);
    EXPECT_NEAR(RbfWarp(c, d, {k, 30.0, 1e4}).displacement(c.row(2))(0, 1), affine, 1e-2) << name;
  }
}

TEST(RbfWarp, LeaveOneOutMatchesRefittingWithoutEachCentre) {
  Points c(10, 3);
  c << irregular_points(), 21, -13, 4, -8, 35, -20;
  const Points d = bumps(c);
  for (const auto& name : rbf_kernel_names()) {
    const RbfOptions o{rbf_kernel_from_name(name), 30.0, 0.0};
    const auto loo = RbfWarp(c, d, o).leave_one_out_errors();
    for (Eigen::Index k = 0; k < c.rows(); ++k) {
      Points ck(c.rows() - 1, 3), dk(c.rows() - 1, 3);
      for (Eigen::Index i = 0, j = 0; i < c.rows(); ++i) {
        if (i == k) continue;
        ck.row(j) = c.row(i);
        dk.row(j++) = d.row(i);
      }
      const Eigen::RowVector3d predicted = RbfWarp(ck, dk, o).displacement(c.row(k));
      EXPECT_LT((loo.row(k) - (d.row(k) - predicted)).norm(), 1e-7) << name << " centre " << k;
    }
  }
}

TEST(RbfWarp, RefusesBadCentres) {
  const Points c = irregular_points();
  const Points d = bumps(c);
  Points dup = c;
  dup.row(6) = dup.row(1);
  testing::expect_refused([&] { RbfWarp w(dup, d); }, {"centres 1 and 6 coincide"});
  Points flat = c;
  flat.col(2).setZero();
  EXPECT_THROW(RbfWarp(flat, d), InvalidInput);
  EXPECT_THROW(RbfWarp(c.topRows(3), d.topRows(3)), InvalidInput);
  EXPECT_THROW(RbfWarp(c, d.topRows(7)), InvalidInput);
  Points nan = d;
  nan(0, 0) = std::nan("");
  EXPECT_THROW(RbfWarp(c, nan), InvalidInput);
  EXPECT_THROW(RbfWarp(c, d, {RbfKernel::Thesis, 0.0, 0.0}), InvalidInput);
  EXPECT_THROW(RbfWarp(c, d, {RbfKernel::Thesis, 1.0, -1.0}), InvalidInput);
}

TEST(RbfWarp, ReportsASingularSystem) {
  // A Gaussian far wider than the point spread makes every kernel row the same to precision.
  const Points c = irregular_points();
  EXPECT_THROW(RbfWarp(c, bumps(c), {RbfKernel::Gaussian, 1e7, 0.0}), SolverError);
}

}  // namespace
}  // namespace mimic
