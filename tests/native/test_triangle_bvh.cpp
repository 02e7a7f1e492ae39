#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <limits>
#include <string>

#include "fixtures.h"
#include "mimic/distance_point_triangle.h"
#include "mimic/errors.h"
#include "mimic/triangle_bvh.h"

namespace mimic {
namespace {

using namespace mimic::testing;

TEST(TriangleBvh, ClosestPointsOnAGridAndItsBoundary) {
  Points v;
  Triangles f;
  grid(4, v, f);
  const TriangleBvh bvh(v, f);
  Points q(3, 3);
  q << 1.3, 2.4, 2.0, 6.0, 2.5, 0.0, 1.5, 1.5, -0.25;
  const SurfaceHits h = bvh.closest_points(q);
  EXPECT_TRUE(h.points.row(0).isApprox(Eigen::RowVector3d(1.3, 2.4, 0.0), 1e-12));
  EXPECT_NEAR(h.distance[0], 2.0, 1e-12);
  EXPECT_FALSE(h.on_boundary[0]);
  EXPECT_TRUE(h.points.row(1).isApprox(Eigen::RowVector3d(4.0, 2.5, 0.0), 1e-12));
  EXPECT_NEAR(h.distance[1], 2.0, 1e-12);
  EXPECT_TRUE(h.on_boundary[1]);
  EXPECT_NEAR(h.normals(2, 2), 1.0, 1e-12);
  EXPECT_NEAR(h.distance[2], 0.25, 1e-12);
  const SurfaceHits near = bvh.closest_points(q, 1.0);  // the first two are 2 away
  EXPECT_EQ(near.triangle[0], -1);
  EXPECT_TRUE(std::isnan(near.distance[1]));
  EXPECT_GE(near.triangle[2], 0);
}

TEST(TriangleBvh, RaysHitNearestAndBothWays) {
  Points v;
  Triangles f;
  grid(4, v, f);
  const TriangleBvh bvh(v, f);
  Points o(3, 3), d(3, 3);
  o << 0.5, 0.5, 5.0, 2.5, 1.5, -3.0, 9.0, 9.0, 1.0;
  d << 0, 0, -2.0, 0, 0, -1.0, 0, 0, -1.0;
  const SurfaceHits one = bvh.ray_cast(o, d, false);
  EXPECT_NEAR(one.distance[0], 5.0, 1e-6);
  EXPECT_TRUE(one.points.row(0).isApprox(Eigen::RowVector3d(0.5, 0.5, 0.0), 1e-6));
  EXPECT_EQ(one.triangle[1], -1);  // points away from the grid
  EXPECT_EQ(one.triangle[2], -1);  // misses it
  const SurfaceHits both = bvh.ray_cast(o, d, true);
  EXPECT_NEAR(both.distance[1], 3.0, 1e-6);
  EXPECT_EQ(both.triangle[2], -1);
  EXPECT_EQ(bvh.ray_cast(o, d, true, 4.0).triangle[0], -1);  // beyond max_distance
}

TEST(TriangleBvh, RefusesEmptyAndBadInput) {
  EXPECT_THROW(TriangleBvh(Points(3, 3), Triangles(0, 3)), InvalidInput);
  Points v;
  Triangles f;
  grid(1, v, f);
  f(0, 2) = 9;
  EXPECT_THROW(TriangleBvh(v, f), InvalidInput);
  grid(1, v, f);
  v(0, 0) = std::nan("");
  EXPECT_THROW(TriangleBvh(v, f), InvalidInput);
}

}  // namespace
}  // namespace mimic

namespace mimic {
namespace {

// Runs `test` with each closest-point search this machine has: eight triangles at once (AVX2)
// where it can, and four (MIMIC_NO_AVX2 set). The search is chosen when a BVH's point structure
// is built, which is inside `test`.
void with_each_search_width(const std::function<void()>& test) {
  const char* const given = std::getenv("MIMIC_NO_AVX2");  // the caller's, put back after
  const std::string kept = given ? given : "";
  setenv("MIMIC_NO_AVX2", "1", 1);
  EXPECT_EQ(closest_point_lanes(), 4);
  {
    SCOPED_TRACE("four triangles at once");
    test();
  }
  unsetenv("MIMIC_NO_AVX2");
  if (closest_point_lanes() == 8) {
    SCOPED_TRACE("eight triangles at once");
    test();
  }
  if (given) setenv("MIMIC_NO_AVX2", kept.c_str(), 1);
}

// The reference: the distance from p to the nearest of all the triangles, each measured in
// double.
double distance_by_every_triangle(const Points& v, const Triangles& f, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index t = 0; t < f.rows(); ++t) {
    const Eigen::Vector3d a = v.row(f(t, 0)), b = v.row(f(t, 1)), c = v.row(f(t, 2));
    const Eigen::Vector3d w = closest_point_on_triangle(p, a, b, c);
    best = std::min(best, (w[0] * a + w[1] * b + w[2] * c - p).norm());
  }
  return best;
}

void expect_closest_points_match_brute_force(int segments, int rings, int queries) {
  Points v;
  Triangles f;
  testing::cylinder(10.0, 30.0, segments, rings, v, f);
  for (Eigen::Index i = 0; i < v.rows(); ++i) v(i, 0) += 0.3 * std::sin(0.7 * v(i, 1));  // a kink
  const TriangleBvh bvh(v, f);
  Points q = Points::Random(queries, 3) * 25.0;  // inside, outside, above, below
  const SurfaceHits h = bvh.closest_points(q);
  Eigen::VectorXd hint = Eigen::VectorXd::Constant(q.rows(), 40.0);
  const SurfaceHits hinted = bvh.closest_points(q, 50.0, hint);
  for (Eigen::Index i = 0; i < q.rows(); ++i) {
    const double best = distance_by_every_triangle(v, f, q.row(i).transpose());
    ASSERT_NEAR(h.distance[i], best, 1e-5) << i;
    ASSERT_NEAR((h.points.row(i) - q.row(i)).norm(), best, 1e-5) << i;
    if (best < 40.0) ASSERT_NEAR(hinted.distance[i], best, 1e-5) << i;
  }
}

// Rays go to Embree in packets of neighbours: a count that is no multiple of the packet size,
// rays without a direction, rays that miss, and both directions must each come out as one ray
// traced alone against every triangle.
TEST(TriangleBvh, RaysMatchBruteForce) {
  Points v;
  Triangles f;
  testing::cylinder(10.0, 30.0, 40, 16, v, f);
  const TriangleBvh bvh(v, f);
  const Eigen::Index n = 1003;
  Points o = Points::Random(n, 3) * 14.0, d = Points::Random(n, 3);
  o.col(1).array() += 15.0;
  for (Eigen::Index i = 0; i < n; i += 97) d.row(i).setZero();
  for (const bool both : {false, true}) {
    for (const double reach : {std::numeric_limits<double>::infinity(), 6.0}) {
      const SurfaceHits h = bvh.ray_cast(o, d, both, reach);
      for (Eigen::Index i = 0; i < n; ++i) {
        double best = reach;  // |t| of the nearest hit within reach
        if (d.row(i).norm() > 0.0) {
          const Eigen::Vector3d dir = d.row(i).normalized().transpose();
          const Eigen::Vector3d org = o.row(i).transpose();
          for (Eigen::Index t = 0; t < f.rows(); ++t) {
            const Eigen::Vector3d a = v.row(f(t, 0)), e1 = v.row(f(t, 1)) - v.row(f(t, 0)),
                                  e2 = v.row(f(t, 2)) - v.row(f(t, 0));
            const Eigen::Vector3d p = dir.cross(e2), s = org - a, q = s.cross(e1);
            const double det = e1.dot(p), u = s.dot(p) / det, w = dir.dot(q) / det,
                         at = e2.dot(q) / det;
            if (u < 0.0 || w < 0.0 || u + w > 1.0 || (!both && at < 0.0)) continue;
            best = std::min(best, std::abs(at));
          }
        }
        if (best < reach) {
          ASSERT_GE(h.triangle[i], 0) << i;
          ASSERT_NEAR(h.distance[i], best, 1e-4) << i;
        } else {
          ASSERT_EQ(h.triangle[i], -1) << i;
        }
      }
    }
  }
}

TEST(TriangleBvh, ClosestPointsMatchBruteForce) {
  with_each_search_width([] {
    expect_closest_points_match_brute_force(48, 20, 2000);
    // Big enough that the tree's top is built by parallel tasks.
    expect_closest_points_match_brute_force(400, 120, 150);
  });
}

// A leaf's triangles are measured four at a time in float, without branches, and only the
// nearest few again in double. Triangles that are not proper triangles take other paths there:
// a corner repeated (two edges of zero length), three corners on a line (no normal), slivers
// (a normal that rounds badly), and triangles far bigger than their neighbours. Each query must
// still find the same distance as a search of every triangle in double.
TEST(TriangleBvh, ClosestPointsOnDegenerateAndSliverTriangles) {
  Points v;
  Triangles f;
  grid(12, v, f);  // 288 triangles over [0, 12]^2
  std::vector<Eigen::RowVector3d> extra;
  std::vector<Eigen::RowVector3i> faces;
  auto add = [&](const Eigen::RowVector3d& a, const Eigen::RowVector3d& b,
                 const Eigen::RowVector3d& c) {
    const int n = static_cast<int>(v.rows() + extra.size());
    extra.insert(extra.end(), {a, b, c});
    faces.emplace_back(n, n + 1, n + 2);
  };
  for (int i = 0; i < 6; ++i) {
    const double x = 2.0 * i, z = 0.5 + 0.3 * i;
    add({x, 3.0, z}, {x, 3.0, z}, {x + 1.0, 4.0, z});               // a corner twice
    add({x, 6.0, z}, {x + 0.5, 6.5, z}, {x + 1.0, 7.0, z});         // a line
    add({x, 8.0, z}, {x, 8.0, z}, {x, 8.0, z});                     // a point
    add({x, 9.0, z}, {x + 3.0, 9.0, z}, {x + 1.5, 9.0 + 1e-5, z});  // a sliver
  }
  add({-40.0, -40.0, 2.5}, {60.0, -40.0, 2.5}, {10.0, 60.0, 2.5});  // spans everything
  const Eigen::Index nv = v.rows();
  v.conservativeResize(nv + static_cast<Eigen::Index>(extra.size()), 3);
  for (size_t i = 0; i < extra.size(); ++i) v.row(nv + static_cast<Eigen::Index>(i)) = extra[i];
  const Eigen::Index nf = f.rows();
  f.conservativeResize(nf + static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i) f.row(nf + static_cast<Eigen::Index>(i)) = faces[i];
  Points q = Points::Random(3000, 3);
  q.col(0) = (q.col(0).array() + 1.0) * 7.0 - 1.0;
  q.col(1) = (q.col(1).array() + 1.0) * 7.0 - 1.0;
  q.col(2) = q.col(2).array() * 4.0 + 1.0;
  with_each_search_width([&] {
    const TriangleBvh bvh(v, f);
    const SurfaceHits h = bvh.closest_points(q);
    int on_extra = 0;
    for (Eigen::Index i = 0; i < q.rows(); ++i) {
      const double best = distance_by_every_triangle(v, f, q.row(i).transpose());
      ASSERT_NEAR(h.distance[i], best, 1e-5) << i;
      ASSERT_NEAR((h.points.row(i) - q.row(i)).norm(), best, 1e-5) << i;
      on_extra += h.triangle[i] >= nf;
    }
    EXPECT_GT(on_extra, 300);  // the odd triangles are found, not only the grid's
  });
}

// The tree splits runs of triangles where their Morton codes differ; a run that shares one
// code (a dense patch far smaller than one cell of the curve's grid) is halved by position,
// and a mesh of a single triangle is a root with one leaf.
TEST(TriangleBvh, ClosestPointsWhenTrianglesShareAMortonCell) {
  Points v;
  Triangles f;
  grid(30, v, f);  // 1800 triangles over [0, 30]^2 ...
  v *= 1e-6;       // ... shrunk into one cell of the grid below
  const Eigen::Index n = v.rows();
  v.conservativeResize(n + 3, 3);
  v.bottomRows(3) << 1000.0, 0.0, 0.0, 1001.0, 0.0, 0.0, 1000.0, 1.0, 0.0;  // spans the grid
  f.conservativeResize(f.rows() + 1, 3);
  f.bottomRows(1) << static_cast<int>(n), static_cast<int>(n + 1), static_cast<int>(n + 2);
  with_each_search_width([&] {
    const TriangleBvh bvh(v, f);
    Points q(4, 3);
    q << 12e-6, 7e-6, 2.0, 31e-6, 15e-6, -1.0, 1000.25, 0.25, 3.0, 500.0, 0.0, 0.0;
    const SurfaceHits h = bvh.closest_points(q);
    EXPECT_NEAR(h.distance[0], 2.0, 1e-9);
    EXPECT_TRUE(h.points.row(0).isApprox(Eigen::RowVector3d(12e-6, 7e-6, 0.0), 1e-6));
    EXPECT_NEAR(h.distance[1], std::hypot(1e-6, 1.0), 1e-9);
    EXPECT_TRUE(h.on_boundary[1]);
    EXPECT_EQ(h.triangle[2], f.rows() - 1);
    EXPECT_NEAR(h.distance[2], 3.0, 1e-9);
    EXPECT_NEAR(h.distance[3], 500.0 - 30e-6, 1e-6);  // the patch's far corner, not the triangle

    Points one(3, 3);
    one << 0, 0, 0, 1, 0, 0, 0, 1, 0;
    Triangles tri(1, 3);
    tri << 0, 1, 2;
    const TriangleBvh single(one, tri);
    const SurfaceHits s = single.closest_points(Points(Eigen::RowVector3d(2.0, 2.0, 1.0)));
    EXPECT_EQ(s.triangle[0], 0);
    EXPECT_NEAR(s.distance[0], std::sqrt(1.5 * 1.5 * 2 + 1.0), 1e-12);
  });
}

}  // namespace
}  // namespace mimic
