#pragma once
/// @file normals.h
/// Face and vertex normals of a triangle mesh.

#include <Eigen/Core>

#include "mimic/types.h"

namespace mimic {

/// #F by 3 unit face normals (right-handed corner order); zero for degenerate triangles.
Points face_normals(const PointsRef& vertices, const TrianglesRef& triangles);

/// #V by 3 unit vertex normals, area-weighted; zero where a vertex has no non-degenerate face.
Points vertex_normals(const PointsRef& vertices, const TrianglesRef& triangles);

}  // namespace mimic
