#pragma once
/// @file smoothing.h
/// Mesh smoothing restricted to a vertex mask (thesis 3.1.4 and 3.2.3): the uniform Laplacian
/// of eq. 3.12, Taubin's λ|μ smoothing that does not shrink, and border smoothing where a
/// fitted face meets the untouched generic head.

#include <Eigen/SparseCore>

#include "mimic/mesh_topology.h"
#include "mimic/types.h"

namespace mimic {

/// v ← v + factor · (mean of the 1-ring − v), eq. 3.12, for the vertices in `mask` (all when
/// empty), `iterations` times. Each pass reads the previous pass's positions (Jacobi).
/// @param[in] vertices  #V by 3
/// @param[in] factor    0.5 in the thesis; 1 replaces a vertex by its neighbours' mean
/// @param[in] mask      #V flags or empty
Points laplacian_smooth(const PointsRef& vertices, const MeshTopology& topology, double factor,
                        int iterations, const Mask& mask = Mask());

/// Taubin smoothing: alternating passes with factor λ > 0 and μ < −λ, which remove noise
/// without the shrinking of plain Laplacian smoothing. One iteration is one λ and one μ pass.
Points taubin_smooth(const PointsRef& vertices, const MeshTopology& topology, double lambda,
                     double mu, int iterations, const Mask& mask = Mask());

/// The vertices where `region` meets the rest: those of the region with a neighbour outside it
/// and those outside with a neighbour in it, grown by `width` − 1 further rings.
Mask border_ring(const MeshTopology& topology, const Mask& region, int width = 1);

/// Border smoothing (thesis 3.1.4): the vertices of the border ring of `region` replaced by the
/// mean of their 1-ring, `passes` times (two in the thesis).
Points border_smooth(const PointsRef& vertices, const MeshTopology& topology, const Mask& region,
                     int passes = 2, int width = 1);

}  // namespace mimic
