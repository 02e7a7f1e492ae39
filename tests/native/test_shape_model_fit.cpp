#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "fixtures.h"
#include "mimic/errors.h"
#include "mimic/shape_model_fit.h"
#include "refusals.h"

namespace mimic {
namespace {

// A 10 by 10 grid (the model's base) with two components, a bowl and a saddle, in z; the scan is
// a 40 by 40 grid of the same surface with 0.6 of the bowl and 0.3 of the saddle, so every base
// vertex can lie exactly on it; `size` scales the scan about the grid's centre.
double bowl(double x, double y) { return ((x - 5) * (x - 5) + (y - 5) * (y - 5)) / 25.0; }
double saddle(double x, double y) { return (x - 5) * (y - 5) / 25.0; }

struct BowlAndSaddle {
  explicit BowlAndSaddle(double size = 1.0) {
    testing::grid(10, base, faces);
    basis = ShapeBasis::Zero(3 * base.rows(), 2);
    for (Eigen::Index i = 0; i < base.rows(); ++i) {
      basis(3 * i + 2, 0) = static_cast<float>(bowl(base(i, 0), base(i, 1)));
      basis(3 * i + 2, 1) = static_cast<float>(saddle(base(i, 0), base(i, 1)));
    }
    Points sv;
    Triangles sf;
    testing::grid(40, sv, sf);
    sv *= 0.25;
    for (Eigen::Index i = 0; i < sv.rows(); ++i) {
      sv(i, 2) = 0.6 * bowl(sv(i, 0), sv(i, 1)) + 0.3 * saddle(sv(i, 0), sv(i, 1));
    }
    const Eigen::RowVector3d centre(5.0, 5.0, 0.0);
    sv = ((sv.rowwise() - centre) * size).rowwise() + centre;
    scan = std::make_unique<TriangleBvh>(sv, sf);
    truth = base;
    for (Eigen::Index i = 0; i < base.rows(); ++i) {
      truth(i, 2) = 0.6 * bowl(base(i, 0), base(i, 1)) + 0.3 * saddle(base(i, 0), base(i, 1));
    }
    truth = ((truth.rowwise() - centre) * size).rowwise() + centre;
    for (int l = 0; l < 4; ++l) {
      const int v = (3 + 4 * (l / 2)) * 11 + 3 + 4 * (l % 2);
      landmarks.corners.conservativeResize(l + 1, 3);
      landmarks.corners.row(l) << v, v, v;
      landmarks.weights.conservativeResize(l + 1, 3);
      landmarks.weights.row(l) << 1.0, 0.0, 0.0;
      landmarks.targets.conservativeResize(l + 1, 3);
      landmarks.targets.row(l) = truth.row(v);
    }
  }
  ShapeModelFitResult fit(const Eigen::Vector2d& lower, const Eigen::Vector2d& upper,
                          int iterations = 20) const {
    ShapeModelFitOptions o;
    o.iterations = iterations;
    o.tolerance = 1e-9;
    const ShapeModel model(base, basis, Eigen::Vector2d::Ones(), Eigen::Vector2d::Constant(1e-9),
                           lower, upper);
    return ShapeModelFit(model, faces, Mask::Constant(base.rows(), true), landmarks, o).fit(*scan);
  }
  Points base, truth;
  Triangles faces;
  ShapeBasis basis;
  std::unique_ptr<TriangleBvh> scan;
  LandmarkConstraints landmarks;
};

TEST(ShapeModelFit, RecoversTheCoefficientsOfAShapeItCanMake) {
  const BowlAndSaddle s;
  const double inf = std::numeric_limits<double>::infinity();
  const ShapeModelFitResult r =
      s.fit(Eigen::Vector2d::Constant(-inf), Eigen::Vector2d::Constant(inf));
  EXPECT_NEAR(r.coefficients[0], 0.6, 1e-6);
  EXPECT_NEAR(r.coefficients[1], 0.3, 1e-6);
  EXPECT_LT((r.vertices - s.truth).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_NEAR(r.scale, 1.0, 1e-6);
  EXPECT_TRUE(r.rotation.isApprox(Eigen::Matrix3d::Identity(), 1e-6));
  EXPECT_EQ(r.orientation, 1.0);
  ASSERT_FALSE(r.iterations.empty());
  EXPECT_LT(r.iterations.back().rms_plane, 1e-6);
}

TEST(ShapeModelFit, MeasuresTheScale) {
  const BowlAndSaddle s(1.05);
  const double inf = std::numeric_limits<double>::infinity();
  const ShapeModelFitResult r =
      s.fit(Eigen::Vector2d::Constant(-inf), Eigen::Vector2d::Constant(inf));
  EXPECT_NEAR(r.scale, 1.05, 1e-6);
  EXPECT_NEAR(r.coefficients[0], 0.6, 1e-5);
  EXPECT_NEAR(r.coefficients[1], 0.3, 1e-5);
  EXPECT_LT((r.vertices - s.truth).cwiseAbs().maxCoeff(), 1e-5);
  // The Gauss-Newton step is the right one: the first alone takes the scale most of the way
  // (a fit that only converged would agree in the end, whatever its steps).
  const ShapeModelFitResult first =
      s.fit(Eigen::Vector2d::Constant(-inf), Eigen::Vector2d::Constant(inf), 1);
  EXPECT_NEAR(first.scale, 1.05, 0.01);
  EXPECT_NEAR(first.coefficients[0], 0.6, 0.05);
}

TEST(ShapeModelFit, KeepsItsCoefficientsInTheirBounds) {
  const BowlAndSaddle s;
  const double inf = std::numeric_limits<double>::infinity();
  // The bowl may not reach 0.6; the saddle is held at 0.
  const ShapeModelFitResult r = s.fit(Eigen::Vector2d(-inf, 0.0), Eigen::Vector2d(0.4, 0.0));
  EXPECT_EQ(r.coefficients[0], 0.4);
  EXPECT_EQ(r.coefficients[1], 0.0);
  EXPECT_GT(r.iterations.back().rms_plane, 1e-3);  // it cannot reach the scan, and says so
}

// The model set up and fitted in one go, as the binding does.
ShapeModelFitResult fit_once(const PointsRef& base, const ShapeBasisRef& basis,
                             const Eigen::VectorXd& column_scale, const Eigen::VectorXd& prior,
                             const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                             const TrianglesRef& faces, const Mask& fitted, const TriangleBvh& scan,
                             const LandmarkConstraints& landmarks,
                             const ShapeModelFitOptions& options) {
  const ShapeModel model(base, basis, column_scale, prior, lower, upper);
  return ShapeModelFit(model, faces, fitted, landmarks, options).fit(scan);
}

TEST(ShapeModelFit, RefusesBadInput) {
  const BowlAndSaddle s;
  const Eigen::Vector2d lo = Eigen::Vector2d::Zero(), hi = Eigen::Vector2d::Ones();
  const ShapeModelFitOptions o;
  const Mask all = Mask::Constant(s.base.rows(), true);
  testing::expect_refused(
      [&] {
        fit_once(s.base, s.basis.topRows(30), Eigen::Vector2d::Ones(), lo, lo, hi, s.faces, all,
                 *s.scan, s.landmarks, o);
      },
      {"the basis (3 rows a vertex) has 30 entries, needs 363"});
  testing::expect_refused(
      [&] {
        fit_once(s.base, s.basis, Eigen::Vector3d::Ones(), lo, lo, hi, s.faces, all, *s.scan,
                 s.landmarks, o);
      },
      {"column_scale has 3 entries, needs 2"});
  testing::expect_refused(
      [&] {
        fit_once(s.base, s.basis, Eigen::Vector2d::Ones(), lo, lo, hi, s.faces,
                 Mask::Constant(s.base.rows(), false), *s.scan, s.landmarks, o);
      },
      {"no vertex is in the fitted region"});
  // Landmarks checked as the ICP checks them (one rule, LandmarkConstraints::validate).
  LandmarkConstraints nan_target = s.landmarks, off_mesh = s.landmarks;
  nan_target.targets(0, 1) = std::numeric_limits<double>::quiet_NaN();
  off_mesh.corners(0, 2) = static_cast<int>(s.base.rows());
  for (const auto& [bad, part] :
       {std::pair{nan_target, std::string("landmark targets contains NaN")},
        std::pair{off_mesh, std::string("a landmark refers to a vertex outside the template")}}) {
    testing::expect_refused(
        [&] {
          fit_once(s.base, s.basis, Eigen::Vector2d::Ones(), lo, lo, hi, s.faces, all, *s.scan, bad,
                   o);
        },
        {part});
  }
  ShapeModelFitOptions negative;
  negative.landmark_weight = -1.0;
  testing::expect_refused(
      [&] {
        fit_once(s.base, s.basis, Eigen::Vector2d::Ones(), lo, lo, hi, s.faces, all, *s.scan,
                 s.landmarks, negative);
      },
      {"needs landmark_weight, tolerance, trim_deviations and trim_floor >= 0"});
  Points far = s.base;
  far.col(2).array() += 100.0;  // nothing within reach: no matches (and no landmarks to hold)
  testing::expect_refused(
      [&] {
        fit_once(far, s.basis, Eigen::Vector2d::Ones(), lo, lo, hi, s.faces, all, *s.scan,
                 LandmarkConstraints{}, o);
      },
      {"found only 0 matches"});
}

}  // namespace
}  // namespace mimic
