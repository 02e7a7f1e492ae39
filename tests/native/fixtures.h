#pragma once
// Tiny exact meshes and point sets shared by the core's tests.
#include <memory>

#include "mimic/triangle_bvh.h"
#include "mimic/types.h"

namespace mimic::testing {

/// The 12 vertices of a regular icosahedron on the unit sphere, and its 20 outward triangles.
Points icosahedron_vertices();
Triangles icosahedron_faces();

/// A rotation about a unit axis by an angle (radians).
Eigen::Matrix3d rotation(const Eigen::Vector3d& axis, double angle);

/// Eight non-coplanar points of an irregular shape, in "mm".
Points irregular_points();

}  // namespace mimic::testing

namespace mimic::testing {

/// A flat n by n grid of unit squares in the z = 0 plane, corner (0, 0), split into triangles
/// facing +z. Vertex (i, j) is i * (n + 1) + j at (j, i, 0).
void grid(int n, Points& vertices, Triangles& triangles);

/// An open cylinder of radius r around the y axis, `rings` rows from y = 0 to y = height, with
/// outward-facing triangles.
void cylinder(double r, double height, int segments, int rings, Points& vertices,
              Triangles& triangles);

// An n by n grid of unit squares (the head) and the same grid one unit above it (the scan).
struct GridUnderPlane {
  explicit GridUnderPlane(int n) {
    Points scan_v;
    Triangles scan_f;
    grid(n, scan_v, scan_f);
    scan_v.col(2).setConstant(1.0);
    scan = std::make_unique<TriangleBvh>(scan_v, scan_f);
    grid(n, head, faces);
  }
  std::unique_ptr<TriangleBvh> scan;
  Points head;
  Triangles faces;
};

}  // namespace mimic::testing
