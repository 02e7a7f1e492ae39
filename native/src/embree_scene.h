#pragma once
// The Embree scene of a triangle mesh, as TriangleBvh builds it for rays, and the one Embree
// device of the process. Private to the core (and its benchmark of peers, bench/native).

#include <embree3/rtcore.h>

#include "mimic/types.h"

namespace mimic::detail {

/// One Embree device for the process, made on first use and never released: a device starts
/// Embree's thread pool, which costs about as much as building a scan's BVH, and Embree's advice
/// is one device per application.
/// @throws SolverError when Embree cannot make one
RTCDevice embree_device();

/// A committed scene of the mesh (float vertices, the quickest build), for the caller to release.
/// @pre finite vertices, valid indices (TriangleBvh checks them)
/// @throws SolverError when Embree fails to build it
RTCScene embree_triangle_scene(RTCDevice device, const Points& vertices,
                               const Triangles& triangles);

}  // namespace mimic::detail
