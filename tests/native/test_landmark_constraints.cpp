#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "mimic/errors.h"
#include "mimic/landmark_constraints.h"
#include "refusals.h"

namespace mimic {
namespace {

LandmarkConstraints two_landmarks() {
  LandmarkConstraints lm;
  lm.corners.resize(2, 3);
  lm.corners << 0, 1, 2, 3, 3, 3;
  lm.weights.resize(2, 3);
  lm.weights << 0.2, 0.3, 0.5, 1.0, 0.0, 0.0;
  lm.targets.resize(2, 3);
  lm.targets << 1.0, 2.0, 3.0, -1.0, 0.0, 4.0;
  return lm;
}

TEST(LandmarkConstraints, AcceptsLandmarksOnTheMeshAndNamesWhatIsWrong) {
  EXPECT_NO_THROW(two_landmarks().validate(4, "here"));
  EXPECT_NO_THROW(LandmarkConstraints{}.validate(4, "here"));  // none at all
  LandmarkConstraints rows = two_landmarks(), off = two_landmarks(), nan = two_landmarks();
  rows.targets.conservativeResize(1, 3);
  off.corners(1, 0) = 4;
  nan.weights(0, 1) = std::numeric_limits<double>::quiet_NaN();
  testing::expect_refused([&] { rows.validate(4, "here"); },
                          {"here: landmark corners, weights and targets must have the same rows"});
  testing::expect_refused([&] { off.validate(4, "here"); },
                          {"here: a landmark refers to a vertex outside the template"});
  testing::expect_refused([&] { nan.validate(4, "here"); }, {"landmark weights contains NaN"});
}

}  // namespace
}  // namespace mimic
