#include <gtest/gtest.h>

#include <cmath>

#include "fixtures.h"
#include "mimic/errors.h"
#include "mimic/harmonic_extension.h"
#include "mimic/mesh_topology.h"

namespace mimic {
namespace {

using namespace mimic::testing;

TEST(HarmonicExtension, HarmonicExtensionInterpolatesTheBandAndIsAProjection) {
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
