#pragma once
/// @file clone_thesis.h
/// The thesis's expression cloning (3.2.2-3.2.3): motion vectors scaled by the heads' bounding
/// boxes, then one Laplacian smoothing pass.

#include "mimic/mesh_topology.h"
#include "mimic/types.h"

namespace mimic {

/// Thesis 3.2.2–3.2.3: the target neutral plus the motion vectors scaled per axis by the ratio of
/// the target's bounding box to the source's (eq. 3.10–3.11), times `intensity`, then one
/// Laplacian smoothing pass of factor `smoothing` (eq. 3.12) over the whole head.
/// @param[in] target_neutral  #V by 3
/// @param[in] motion          #V by 3, in the target's orientation
/// @param[in] source          #V by 3, the source model whose box is measured
Points clone_thesis(const PointsRef& target_neutral, const PointsRef& motion,
                    const PointsRef& source, const MeshTopology& topology, double intensity = 1.0,
                    double smoothing = 0.5);

}  // namespace mimic
