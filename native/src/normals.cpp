#include "mimic/normals.h"

#include <omp.h>

#include <Eigen/Geometry>
#include <string>

#include "mimic/errors.h"

namespace mimic {

Points face_normals(const PointsRef& vertices, const TrianglesRef& triangles) {
  detail::require_triangle_indices(triangles, vertices.rows(), __func__);
  Points n(triangles.rows(), 3);
#pragma omp parallel for schedule(static)
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    const Eigen::RowVector3d a = vertices.row(triangles(f, 0));
    const Eigen::RowVector3d c =
        (vertices.row(triangles(f, 1)) - a).cross(vertices.row(triangles(f, 2)) - a);
    const double len = c.norm();
    n.row(f) = len > 0.0 ? Eigen::RowVector3d(c / len) : Eigen::RowVector3d::Zero();
  }
  return n;
}

Points vertex_normals(const PointsRef& vertices, const TrianglesRef& triangles) {
  detail::require_triangle_indices(triangles, vertices.rows(), __func__);
  // Each thread owns a range of vertices: it zeroes them, sums over every face the
  // area-weighted normals that fall on them, and normalises them. No buffer per thread, no
  // wait for the others, and each vertex's sum is taken in face order, the same on any number
  // of threads.
  const Eigen::Index nv = vertices.rows();
  Points n(nv, 3);
#pragma omp parallel
  {
    const Eigen::Index threads = omp_get_num_threads(), me = omp_get_thread_num();
    const Eigen::Index v0 = nv * me / threads, v1 = nv * (me + 1) / threads;
    n.middleRows(v0, v1 - v0).setZero();
    const auto span = static_cast<unsigned>(v1 - v0);
    auto mine = [&](int v) { return static_cast<unsigned>(v - v0) < span; };
    for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
      const int i = triangles(f, 0), j = triangles(f, 1), k = triangles(f, 2);
      const bool oi = mine(i), oj = mine(j), ok = mine(k);
      if (!(oi || oj || ok)) continue;
      const Eigen::RowVector3d a = vertices.row(i);
      // The unnormalised cross product weights each face by twice its area.
      const Eigen::RowVector3d c = (vertices.row(j) - a).cross(vertices.row(k) - a);
      if (oi) n.row(i) += c;
      if (oj) n.row(j) += c;
      if (ok) n.row(k) += c;
    }
    for (Eigen::Index v = v0; v < v1; ++v) {
      const double len = n.row(v).norm();
      if (len > 0.0) n.row(v) /= len;
    }
  }
  return n;
}

}  // namespace mimic
