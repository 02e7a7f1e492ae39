#pragma once
/// @file region_distance.h
/// How far each vertex lies from a region of the mesh: along its edges, or in rings.

#include <Eigen/Core>

#include "mimic/mesh_topology.h"
#include "mimic/types.h"

namespace mimic {

/// Distance from a region along the mesh's edges (Dijkstra, edge lengths in `vertices`): 0 on
/// the region, +infinity beyond `limit` and where the region cannot be reached.
/// @param[in] vertices  #V by 3
/// @param[in] sources   #V flags, the region
/// @throws InvalidInput for mismatched sizes or a negative or NaN limit
Eigen::VectorXd distance_from_region(const MeshTopology& topology, const PointsRef& vertices,
                                     const Mask& sources, double limit);

/// Rings from a region: 0 on it, k on the vertices k edges away, and `max_rings` + 1 beyond
/// `max_rings` or where the region cannot be reached (breadth first over the 1-rings).
/// @param[in] sources  #V flags, the region
/// @throws InvalidInput for a size mismatch or a negative max_rings
Eigen::VectorXi rings_from_region(const MeshTopology& topology, const Mask& sources, int max_rings);

}  // namespace mimic
