#pragma once
/// @file mesh_boundary.h
/// The boundary of a triangle mesh (edges used by one triangle), found without building 1-rings.

#include <Eigen/Core>
#include <vector>

#include "mimic/types.h"

namespace mimic {

/// Boundary edges (used by one triangle) of a triangle mesh, without building 1-rings: per
/// triangle a bit mask (bit k: edge from corner k to corner k+1), and per vertex a flag.
/// @pre indices in [0, num_vertices)
void find_boundary(Eigen::Index num_vertices, const TrianglesRef& triangles,
                   std::vector<unsigned char>& edge_bits, std::vector<bool>& boundary_vertices);

}  // namespace mimic
