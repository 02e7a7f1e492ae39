#include "fixtures.h"

#include <Eigen/Geometry>
#include <cmath>

namespace mimic::testing {

Points icosahedron_vertices() {
  const double p = (1.0 + std::sqrt(5.0)) / 2.0;
  Points v(12, 3);
  v << -1, p, 0, 1, p, 0, -1, -p, 0, 1, -p, 0,  //
      0, -1, p, 0, 1, p, 0, -1, -p, 0, 1, -p,   //
      p, 0, -1, p, 0, 1, -p, 0, -1, -p, 0, 1;
  v.rowwise().normalize();
  return v;
}

Triangles icosahedron_faces() {
  Triangles f(20, 3);
  f << 0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11,  //
      1, 5, 9, 5, 11, 4, 11, 10, 2, 10, 7, 6, 7, 1, 8,   //
      3, 9, 4, 3, 4, 2, 3, 2, 6, 3, 6, 8, 3, 8, 9,       //
      4, 9, 5, 2, 4, 11, 6, 2, 10, 8, 6, 7, 9, 8, 1;
  return f;
}

Eigen::Matrix3d rotation(const Eigen::Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

Points irregular_points() {
  Points p(8, 3);
  p << 0, 0, 0, 40, 2, -3, -5, 55, 10, 12, -30, 25, 33, 41, -18, -27, 8, 31, 6, 17, -40, -15, -22,
      -9;
  return p;
}

}  // namespace mimic::testing

namespace mimic::testing {

void grid(int n, Points& v, Triangles& f) {
  v.resize((n + 1) * (n + 1), 3);
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) v.row(i * (n + 1) + j) << j, i, 0.0;
  f.resize(2 * n * n, 3);
  int k = 0;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const int a = i * (n + 1) + j, b = a + 1, c = a + n + 1, d = c + 1;
      f.row(k++) << a, b, d;
      f.row(k++) << a, d, c;
    }
  }
}

void cylinder(double r, double height, int segments, int rings, Points& v, Triangles& f) {
  const double pi = std::acos(-1.0);
  v.resize(segments * (rings + 1), 3);
  for (int i = 0; i <= rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      const double a = 2.0 * pi * j / segments;
      v.row(i * segments + j) << r * std::sin(a), height * i / rings, r * std::cos(a);
    }
  }
  f.resize(2 * segments * rings, 3);
  int k = 0;
  for (int i = 0; i < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      const int a = i * segments + j, b = i * segments + (j + 1) % segments;
      const int c = a + segments, d = b + segments;
      f.row(k++) << a, b, d;
      f.row(k++) << a, d, c;
    }
  }
}

}  // namespace mimic::testing
