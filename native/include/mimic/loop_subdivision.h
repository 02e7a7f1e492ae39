#pragma once
/// @file loop_subdivision.h
/// Uniform Loop subdivision (thesis 3.1.3) with OpenSubdiv Far, SCHEME_LOOP.
/// The topology and the stencils are built once per template; refining a shape is then one
/// sparse product, so every fitted head of a template reuses them.
///
/// Refined vertex i, for i below the template's vertex count, is the refined position of template
/// vertex i (OpenSubdiv's default ordering: children of vertices come first).

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "mimic/types.h"

namespace mimic {

class LoopSubdivision {
 public:
  /// Builds the refiner and the stencil tables.
  /// @param[in] num_vertices  #V of the control mesh
  /// @param[in] faces         #F by 3 vertex indices; any other column count is refused
  /// @param[in] level         uniform refinement level, 0 to 3 (0 is the identity)
  /// @pre a triangle mesh; boundaries are allowed and kept smooth (edge-only interpolation)
  /// @throws InvalidInput for non-triangles, bad indices, degenerate triangles, a bad level, or
  ///         topology OpenSubdiv refuses (its message is passed on)
  LoopSubdivision(Eigen::Index num_vertices, const Eigen::Ref<const Faces>& faces, int level);

  int level() const { return level_; }
  Eigen::Index num_control_vertices() const { return vertex_stencils_.cols(); }
  Eigen::Index num_refined_vertices() const { return vertex_stencils_.rows(); }
  /// #R by 3 triangles of the refined mesh.
  const Triangles& refined_faces() const { return refined_faces_; }

  /// Loop-refined positions. @param[in] vertices #V by 3 @return #R by 3
  Points refine(const PointsRef& vertices) const;
  /// Linear (OpenSubdiv "varying") refinement of per-vertex values: an edge's new vertex gets the
  /// mean of its two ends. Use it for weights and masks. @param[in] values #V by k @return #R by k
  Attributes refine_linear(const Eigen::Ref<const Attributes>& values) const;

  /// #R by #V stencil weights of refine() and of refine_linear().
  const Eigen::SparseMatrix<double, Eigen::RowMajor>& vertex_stencils() const {
    return vertex_stencils_;
  }
  const Eigen::SparseMatrix<double, Eigen::RowMajor>& linear_stencils() const {
    return linear_stencils_;
  }

 private:
  int level_;
  Eigen::SparseMatrix<double, Eigen::RowMajor> vertex_stencils_;
  Eigen::SparseMatrix<double, Eigen::RowMajor> linear_stencils_;
  Triangles refined_faces_;
};

}  // namespace mimic
