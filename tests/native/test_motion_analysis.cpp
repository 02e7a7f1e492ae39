#include "mimic/motion_analysis.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "refusals.h"

namespace mimic {
namespace {

constexpr double kPi = 3.14159265358979323846;

Points rows(std::initializer_list<std::array<double, 3>> r) {
  Points p(static_cast<Eigen::Index>(r.size()), 3);
  Eigen::Index i = 0;
  for (const auto& v : r) p.row(i++) << v[0], v[1], v[2];
  return p;
}

constexpr int Q1 = 1, Q2 = 2, Q3 = 4, Q4 = 8;  // quadrant bits

TEST(MotionAnalysis, AxesCountInBothQuadrantsBesideThem) {
  // Front plane: right, up, left and down, all of one length.
  const MotionAnalysis a = analyse_motion(rows({{2, 0, 0}, {0, 2, 0}, {-2, 0, 0}, {0, -2, 0}}));
  const PlaneMotion& f = a.front;
  EXPECT_DOUBLE_EQ(f.orientation_deg[0], 0.0);
  EXPECT_DOUBLE_EQ(f.orientation_deg[1], 90.0);
  EXPECT_DOUBLE_EQ(f.orientation_deg[2], 180.0);
  EXPECT_DOUBLE_EQ(f.orientation_deg[3], 270.0);
  // By the signs: h >= 0 and v >= 0 is Q1, h < 0 and v >= 0 Q2, h >= 0 and v < 0 Q4.
  EXPECT_EQ(f.quadrant[0], 1);
  EXPECT_EQ(f.quadrant[1], 1);
  EXPECT_EQ(f.quadrant[2], 2);
  EXPECT_EQ(f.quadrant[3], 4);
  EXPECT_EQ(f.quadrant_bits[0], Q1 | Q4);
  EXPECT_EQ(f.quadrant_bits[1], Q1 | Q2);
  EXPECT_EQ(f.quadrant_bits[2], Q2 | Q3);
  EXPECT_EQ(f.quadrant_bits[3], Q3 | Q4);
  // Lengths of eq. 4.1.
  EXPECT_DOUBLE_EQ(f.length_absolute[1], 2.0);
  EXPECT_DOUBLE_EQ(f.length_vertical[1], 2.0);
  EXPECT_DOUBLE_EQ(f.length_horizontal[1], 0.0);
  EXPECT_DOUBLE_EQ(f.length_horizontal[2], 2.0);
}

TEST(MotionAnalysis, TheOverlapIsThreeDegreesEachSide) {
  auto at = [](double degrees) {
    const double r = degrees * kPi / 180.0;
    return std::array<double, 3>{std::cos(r), std::sin(r), 0.0};
  };
  const MotionAnalysis a =
      analyse_motion(rows({at(45), at(88), at(92.5), at(86), at(357.5), at(93.5), at(225)}));
  const Eigen::VectorXi& bits = a.front.quadrant_bits;
  EXPECT_EQ(bits[0], Q1);
  EXPECT_EQ(bits[1], Q1 | Q2);
  EXPECT_EQ(bits[2], Q1 | Q2);
  EXPECT_EQ(bits[3], Q1);
  EXPECT_EQ(bits[4], Q4 | Q1);
  EXPECT_EQ(bits[5], Q2);
  EXPECT_EQ(bits[6], Q3);
  EXPECT_NEAR(a.front.orientation_deg[6], 225.0, 1e-12);
  // With no overlap, every moving vector is in exactly one quadrant.
  const MotionAnalysis b = analyse_motion(rows({at(88), at(357.5)}), {0.5, 0.0});
  EXPECT_EQ(b.front.quadrant_bits[0], Q1);
  EXPECT_EQ(b.front.quadrant_bits[1], Q4);
}

TEST(MotionAnalysis, ShortInPlaneMotionIsStillOnThatPlaneOnly) {
  // Across the face below the still threshold, well above it toward the viewer: still on the
  // front plane, moving on the side plane.
  const MotionAnalysis a = analyse_motion(rows({{0.4, 0, 3.0}}));
  EXPECT_EQ(a.front.quadrant[0], 0);
  EXPECT_EQ(a.front.quadrant_bits[0], 0);
  EXPECT_TRUE(std::isnan(a.front.orientation_deg[0]));
  EXPECT_DOUBLE_EQ(a.front.length_absolute[0], 0.4);
  // Side plane: horizontal is z.
  EXPECT_EQ(a.side.quadrant[0], 1);
  EXPECT_DOUBLE_EQ(a.side.orientation_deg[0], 0.0);
  EXPECT_DOUBLE_EQ(a.side.length_horizontal[0], 3.0);
  EXPECT_NEAR(a.length_3d[0], std::sqrt(0.16 + 9.0), 1e-15);
}

TEST(MotionAnalysis, ARotationOfTheMouthMovesEachPointAlongItsTangent) {
  // Eight points on a ring about the z axis turned by 10 degrees: each moves along the chord,
  // at its own angle plus 90 plus half the turn.
  const double turn = 10.0 * kPi / 180.0;
  Points motion(8, 3);
  for (int k = 0; k < 8; ++k) {
    const double t = k * kPi / 4.0;
    motion.row(k) << 20.0 * (std::cos(t + turn) - std::cos(t)),
        20.0 * (std::sin(t + turn) - std::sin(t)), 0.0;
  }
  const MotionAnalysis a = analyse_motion(motion);
  for (int k = 0; k < 8; ++k) {
    const double want = std::fmod(k * 45.0 + 90.0 + 5.0, 360.0);
    EXPECT_NEAR(a.front.orientation_deg[k], want, 1e-9) << k;
    EXPECT_NEAR(a.front.length_absolute[k], 2 * 20.0 * std::sin(turn / 2), 1e-12);
  }
}

TEST(MotionAnalysis, RegionStatisticsCountStillVerticesAndTakeNumPysPercentiles) {
  // A pure vertical pull of four lengths and one vertex below the still threshold in the region,
  // and a moving vertex outside it.
  const Points motion = rows({{0, 1, 0}, {0, 2, 0}, {0, 3, 0}, {0, 4, 0}, {0, 0.1, 0}, {5, 5, 5}});
  const MotionAnalysis a = analyse_motion(motion);
  Mask region(6);
  region << true, true, true, true, true, false;
  const RegionStatistics s = region_statistics(a, region);
  EXPECT_EQ(s.vertices, 5);
  // Four moving vertices at 90 degrees count in Q1 and Q2; one is still.
  EXPECT_DOUBLE_EQ(s.front.quadrants[0], 0.8);
  EXPECT_DOUBLE_EQ(s.front.quadrants[1], 0.8);
  EXPECT_DOUBLE_EQ(s.front.quadrants[2], 0.0);
  EXPECT_DOUBLE_EQ(s.front.quadrants[3], 0.0);
  EXPECT_DOUBLE_EQ(s.front.quadrants[4], 0.2);
  // The histogram is over the moving vertices: all in [90, 120).
  EXPECT_DOUBLE_EQ(s.front.orientation_histogram[3], 1.0);
  // Lengths over every vertex of the region: 0.1, 1, 2, 3, 4.
  EXPECT_DOUBLE_EQ(s.front.vertical.mean, 10.1 / 5);
  EXPECT_DOUBLE_EQ(s.front.vertical.median, 2.0);
  EXPECT_NEAR(s.front.vertical.p95, 3.0 + 0.8 * 1.0, 1e-12);  // (n-1) * 0.95 = 3.8
  EXPECT_DOUBLE_EQ(s.front.horizontal.p95, 0.0);
  EXPECT_DOUBLE_EQ(s.motion_3d.median, 2.0);
}

TEST(MotionAnalysis, NoMotionIsEveryVertexStillWithoutDividingByZero) {
  const MotionAnalysis a = analyse_motion(Points::Zero(4, 3));
  const RegionStatistics s = region_statistics(a, Mask::Constant(4, true));
  EXPECT_DOUBLE_EQ(s.front.quadrants[4], 1.0);
  EXPECT_DOUBLE_EQ(s.side.quadrants[4], 1.0);
  for (double f : s.front.orientation_histogram) EXPECT_EQ(f, 0.0);
  EXPECT_EQ(s.front.absolute.p95, 0.0);
  const RegionStatistics none = region_statistics(a, Mask::Constant(4, false));
  EXPECT_EQ(none.vertices, 0);
  EXPECT_EQ(none.front.quadrants[4], 0.0);
  Eigen::VectorXi mirror(4);
  mirror << 1, 0, 3, 2;
  Mask left(4);
  left << true, false, true, false;
  EXPECT_EQ(motion_symmetry(Points::Zero(4, 3), mirror, left), 1.0);
}

TEST(MotionAnalysis, SymmetryOfAMirroredAndOfAOneSidedSmile) {
  // Vertices 0, 1 on the left (x > 0), their partners 2, 3 on the right.
  Eigen::VectorXi mirror(4);
  mirror << 2, 3, 0, 1;
  Mask left(4);
  left << true, true, false, false;
  const Points mirrored = rows({{1, 2, 0.5}, {0.5, -1, 0}, {-1, 2, 0.5}, {-0.5, -1, 0}});
  EXPECT_NEAR(motion_symmetry(mirrored, mirror, left), 1.0, 1e-15);
  // One side moves, the other is still: the sides differ twice as much as they move on average.
  const Points one_sided = rows({{1, 2, 0.5}, {0.5, -1, 0}, {0, 0, 0}, {0, 0, 0}});
  EXPECT_NEAR(motion_symmetry(one_sided, mirror, left), -1.0, 1e-15);
  // Half the motion on the right: |MV - M MV/2| = |MV|/2 against (|MV| + |MV|/2)/2.
  Points half = mirrored;
  half.bottomRows(2) *= 0.5;
  EXPECT_NEAR(motion_symmetry(half, mirror, left), 1.0 - 0.5 / 0.75, 1e-12);
}

TEST(MotionAnalysis, RefusesBadInput) {
  using testing::expect_refused;
  Points nan = Points::Zero(2, 3);
  nan(1, 1) = std::nan("");
  expect_refused([&] { analyse_motion(nan); }, {"analyse_motion", "motion contains NaN"});
  expect_refused([&] { analyse_motion(Points::Zero(2, 3), {-1.0, 3.0}); }, {"min_motion_mm"});
  expect_refused(
      [&] {
        analyse_motion(Points::Zero(2, 3), {0.5, 60.0});
      },
      {"quadrant_overlap_deg must lie in [0, 45)"});
  const MotionAnalysis a = analyse_motion(Points::Zero(2, 3));
  expect_refused([&] { region_statistics(a, Mask::Constant(3, true)); },
                 {"region has 3 entries for 2 vertices"});
  Eigen::VectorXi mirror(2);
  mirror << 1, 7;
  expect_refused([&] { motion_symmetry(Points::Zero(2, 3), mirror, Mask::Constant(2, true)); },
                 {"mirror partner of vertex 1 is 7"});
  expect_refused([&] { motion_symmetry(Points::Zero(2, 3), mirror, Mask::Constant(2, false)); },
                 {"left region is empty"});
}

}  // namespace
}  // namespace mimic
