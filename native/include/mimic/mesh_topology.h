#pragma once
/// @file mesh_topology.h
/// Connectivity of a triangle mesh, built once and shared by smoothing, fitting and measuring:
/// vertex 1-rings (CSR), boundary vertices and edges, and the uniform Laplacian.

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <string>
#include <vector>

#include "mimic/errors.h"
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

namespace detail {

/// Refuses a shape whose row count is not the topology's vertex count.
inline void require_topology_rows(Eigen::Index rows, const MeshTopology& topology,
                                  const std::string& where) {
  if (rows != topology.num_vertices()) {
    throw InvalidInput(where + ": " + std::to_string(rows) + " vertices for a topology of " +
                       std::to_string(topology.num_vertices()));
  }
}

}  // namespace detail

}  // namespace mimic
