#include <gtest/gtest.h>

#include <cmath>

#include "fixtures.h"
#include "mimic/clone_thesis.h"
#include "mimic/errors.h"
#include "mimic/mesh_topology.h"

namespace mimic {
namespace {

using namespace mimic::testing;

TEST(CloneThesis, ThesisCloneScalesByTheBoxes) {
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

}  // namespace
}  // namespace mimic
