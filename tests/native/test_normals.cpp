#include <gtest/gtest.h>
#include <omp.h>

#include <Eigen/Dense>
#include <cmath>

#include "fixtures.h"
#include "mimic/errors.h"
#include "mimic/normals.h"

namespace mimic {
namespace {

using namespace mimic::testing;

TEST(Normals, NormalsOfTheIcosahedronPointOutward) {
  const Points v = icosahedron_vertices();
  const Triangles f = icosahedron_faces();
  const Points fn = face_normals(v, f);
  for (Eigen::Index k = 0; k < f.rows(); ++k) {
    const Eigen::RowVector3d c = (v.row(f(k, 0)) + v.row(f(k, 1)) + v.row(f(k, 2))) / 3.0;
    EXPECT_GT(fn.row(k).dot(c), 0.0);
    EXPECT_NEAR(fn.row(k).norm(), 1.0, 1e-12);
  }
  // By symmetry each vertex normal is the vertex's own direction.
  EXPECT_LT((vertex_normals(v, f) - v).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Normals, VertexNormalsDoNotDependOnTheNumberOfThreads) {
  // Each vertex's sum is taken in face order whatever the threads: the same bits on 1, 2 or 3.
  Points v;
  Triangles f;
  cylinder(2.0, 3.0, 37, 23, v, f);
  for (Eigen::Index i = 0; i < v.rows(); ++i) v(i, 0) += 0.01 * std::sin(7.0 * i);  // uneven
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const Points one = vertex_normals(v, f);
  for (int t : {2, 3}) {
    omp_set_num_threads(t);
    EXPECT_TRUE((vertex_normals(v, f).array() == one.array()).all()) << t << " threads";
  }
  omp_set_num_threads(threads);
}

}  // namespace
}  // namespace mimic
