#pragma once
/// @file snap_to_surface.h
/// The last step of a fit: each matched vertex moved onto the scan along its normal, the
/// correction spread smoothly into the vertices without a match.

#include <Eigen/Core>

#include "mimic/match_rejection.h"
#include "mimic/mesh_topology.h"
#include "mimic/triangle_bvh.h"
#include "mimic/types.h"

namespace mimic {

struct SnapResult {
  Points vertices;  ///< #V by 3
  Mask matched;     ///< vertices moved onto the scan
  MatchRejection rejection;
};

/// Moves each accepted vertex onto the scan along the scan's normal at its closest point (the
/// normal part of the offset only, so nothing slides along the surface), and spreads the same
/// correction smoothly into the vertices that have no match: `diffusion_passes` Jacobi
/// averaging passes over them, the matched ones held fixed, so that no step appears at the
/// edge of a hole. A last step after a fit has found its correspondences.
/// @param[in] vertices    #V by 3
/// @param[in] candidates  #V flags of vertices that may match, or empty for all
SnapResult snap_to_surface(const PointsRef& vertices, const MeshTopology& topology,
                           const TriangleBvh& scan, double orientation,
                           const RejectionOptions& rejection, const Mask& candidates = Mask(),
                           int diffusion_passes = 30);

}  // namespace mimic
