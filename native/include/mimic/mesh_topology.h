#pragma once
/// @file mesh_topology.h
/// Connectivity of a triangle mesh, built once and shared by smoothing, fitting and measuring:
/// vertex 1-rings (CSR), boundary vertices and edges, normals and the uniform Laplacian.

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <vector>

#include "mimic/types.h"

namespace mimic {

class MeshTopology {
 public:
  /// @param[in] num_vertices  #V
  /// @param[in] triangles     #F by 3 vertex indices
  /// @pre indices in [0, #V), no triangle repeats a vertex
  /// @throws InvalidInput otherwise
  MeshTopology(Eigen::Index num_vertices, const TrianglesRef& triangles);

  Eigen::Index num_vertices() const { return static_cast<Eigen::Index>(offsets_.size()) - 1; }
  const Triangles& triangles() const { return triangles_; }

  /// The distinct neighbours of vertex v (its 1-ring), as [begin, end) into neighbour_indices().
  int ring_begin(Eigen::Index v) const { return offsets_[static_cast<size_t>(v)]; }
  int ring_end(Eigen::Index v) const { return offsets_[static_cast<size_t>(v) + 1]; }
  const std::vector<int>& neighbour_indices() const { return neighbours_; }

  /// #V flags: the vertex lies on a boundary edge (an edge with one triangle).
  const std::vector<bool>& boundary_vertices() const { return boundary_vertex_; }
  /// #F bit masks: bit k is set when edge (corner k, corner k+1) of the triangle is a boundary.
  const std::vector<unsigned char>& boundary_edge_bits() const { return boundary_edge_bits_; }
  /// Vertices with no triangle.
  Eigen::Index num_isolated_vertices() const { return isolated_; }

  /// Uniform graph Laplacian D − A (#V by #V, symmetric positive semi-definite).
  Eigen::SparseMatrix<double> graph_laplacian() const;

 private:
  Triangles triangles_;
  std::vector<int> offsets_;
  std::vector<int> neighbours_;
  std::vector<bool> boundary_vertex_;
  std::vector<unsigned char> boundary_edge_bits_;
  Eigen::Index isolated_ = 0;
};

/// Boundary edges (used by one triangle) of a triangle mesh, without building 1-rings: per
/// triangle a bit mask (bit k: edge from corner k to corner k+1), and per vertex a flag.
/// @pre indices in [0, num_vertices)
void find_boundary(Eigen::Index num_vertices, const TrianglesRef& triangles,
                   std::vector<unsigned char>& edge_bits, std::vector<bool>& boundary_vertices);

/// #F by 3 unit face normals (right-handed corner order); zero for degenerate triangles.
Points face_normals(const PointsRef& vertices, const TrianglesRef& triangles);

/// #V by 3 unit vertex normals, area-weighted; zero where a vertex has no non-degenerate face.
Points vertex_normals(const PointsRef& vertices, const TrianglesRef& triangles);

/// Triangles whose normal turned by more than 90° between `reference` and `deformed` (same
/// topology): the fold count of a fit. Degenerate triangles in either count as flipped.
Eigen::Index count_flipped_triangles(const PointsRef& reference, const PointsRef& deformed,
                                     const TrianglesRef& triangles);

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
Eigen::VectorXi rings_from_region(const MeshTopology& topology, const Mask& sources,
                                  int max_rings);

}  // namespace mimic
