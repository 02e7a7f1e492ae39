#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "fixtures.h"
#include "mimic/errors.h"
#include "mimic/mesh_topology.h"
#include "mimic/snap_to_surface.h"
#include "mimic/triangle_bvh.h"

namespace mimic {
namespace {

using namespace mimic::testing;

TEST(SnapToSurface, SnapMovesAlongTheScanNormalAndFillsHoles) {
  GridUnderPlane g(6);
  Points& tv = g.head;
  tv.col(0) *= 0.99;  // slightly off in x: the snap must not slide them back
  const TriangleBvh& scan = *g.scan;
  const MeshTopology topo(tv.rows(), g.faces);
  Mask candidates = Mask::Constant(tv.rows(), true);
  candidates[3 * 7 + 3] = false;  // the centre takes no data
  RejectionOptions o;
  o.reject_boundary = false;
  const SnapResult s = snap_to_surface(tv, topo, scan, 1.0, o, candidates, 50);
  EXPECT_FALSE(s.matched[3 * 7 + 3]);
  EXPECT_LT((s.vertices.col(2).array() - 1.0).abs().maxCoeff(), 1e-9);  // the hole follows too
  EXPECT_LT((s.vertices.col(0) - tv.col(0)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(s.rejection.accepted.count(), tv.rows() - 1);
  EXPECT_THROW(snap_to_surface(tv, topo, scan, 1.0, o, Mask::Constant(3, true), 50), InvalidInput);
}

TEST(SnapToSurface, SnapDiffusionIsJacobiAveragingOverTheUnmatched) {
  // A 13 x 13 grid under a plane 1 above it; a 7 x 7 block of it takes no data. Three passes of
  // averaging reach three rings into the block; its centre stays where it was. The snap must
  // agree with plain Jacobi iteration over the whole mesh.
  GridUnderPlane g(12);
  const Points& tv = g.head;
  const TriangleBvh& scan = *g.scan;
  const MeshTopology topo(tv.rows(), g.faces);
  Mask candidates = Mask::Constant(tv.rows(), true);
  for (int r = 3; r < 10; ++r) {
    for (int c = 3; c < 10; ++c) candidates[13 * r + c] = false;
  }
  RejectionOptions o;
  o.reject_boundary = false;
  constexpr int kPasses = 3;
  const SnapResult s = snap_to_surface(tv, topo, scan, 1.0, o, candidates, kPasses);
  Eigen::VectorXd z = Eigen::VectorXd::Zero(tv.rows());
  for (Eigen::Index v = 0; v < tv.rows(); ++v) z[v] = candidates[v] ? 1.0 : 0.0;
  const auto& nb = topo.neighbour_indices();
  for (int pass = 0; pass < kPasses; ++pass) {
    Eigen::VectorXd next = z;
    for (Eigen::Index v = 0; v < tv.rows(); ++v) {
      if (candidates[v]) continue;
      double sum = 0.0;
      for (int j = topo.ring_begin(v); j < topo.ring_end(v); ++j)
        sum += z[nb[static_cast<size_t>(j)]];
      next[v] = sum / (topo.ring_end(v) - topo.ring_begin(v));
    }
    z = next;
  }
  EXPECT_LT((s.vertices.col(2) - z).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(s.vertices(13 * 6 + 6, 2), 0.0);  // four rings in: out of reach
  EXPECT_GT(s.vertices(13 * 6 + 3, 2), 0.1);  // the block's first ring
  EXPECT_EQ(s.matched.count(), tv.rows() - 49);
}

}  // namespace
}  // namespace mimic
