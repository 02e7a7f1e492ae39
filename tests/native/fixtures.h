#pragma once
// Tiny exact meshes and point sets shared by the core's tests.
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
