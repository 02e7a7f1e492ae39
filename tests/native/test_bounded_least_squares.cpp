#include <gtest/gtest.h>

#include <limits>

#include "mimic/bounded_least_squares.h"
#include "mimic/errors.h"

namespace mimic {
namespace {

TEST(BoundedLeastSquares, HoldsWhatLeavesItsBoxAndSolvesTheRest) {
  const Eigen::VectorXd x =
      bounded_least_squares(Eigen::MatrixXd::Identity(3, 3), Eigen::Vector3d(2.0, -1.0, 0.5),
                            Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones());
  EXPECT_TRUE(x.isApprox(Eigen::Vector3d(1.0, 0.0, 0.5)));
  // Coupled: the free optimum (1/3, 1/3) breaks x0 >= 0.5; held there, x1 = (1 - 0.5) / 2.
  Eigen::Matrix2d h;
  h << 2.0, 1.0, 1.0, 2.0;
  const double inf = std::numeric_limits<double>::infinity();
  const Eigen::VectorXd y = bounded_least_squares(
      h, Eigen::Vector2d(1.0, 1.0), Eigen::Vector2d(0.5, -inf), Eigen::Vector2d(inf, inf));
  EXPECT_NEAR(y[0], 0.5, 1e-12);
  EXPECT_NEAR(y[1], 0.25, 1e-12);
  // A variable with lower = upper stays there.
  const Eigen::VectorXd z = bounded_least_squares(
      h, Eigen::Vector2d(1.0, 1.0), Eigen::Vector2d(0.2, -inf), Eigen::Vector2d(0.2, inf));
  EXPECT_EQ(z[0], 0.2);
  EXPECT_NEAR(z[1], 0.4, 1e-12);
  EXPECT_THROW(bounded_least_squares(h, Eigen::Vector2d(1.0, 1.0), Eigen::Vector2d(1.0, 0.0),
                                     Eigen::Vector2d(0.0, 1.0)),
               InvalidInput);
}

}  // namespace
}  // namespace mimic
