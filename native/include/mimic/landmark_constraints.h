#pragma once
/// @file landmark_constraints.h
/// Landmarks as soft constraints of a fit: each a point of the template's surface (barycentric
/// weights of a triangle's corners) with the position it should take.

#include <Eigen/Core>
#include <string>

#include "mimic/types.h"

namespace mimic {

/// Landmarks as soft constraints: landmark l is Σ_k weights(l,k) · x[corners(l,k)].
struct LandmarkConstraints {
  Eigen::MatrixXi corners;  ///< #L by 3 vertex ids
  Points weights;           ///< #L by 3 barycentric weights
  Points targets;           ///< #L by 3 where the landmarks should be

  /// @throws InvalidInput(`where`: ...) unless the three have one row per landmark, the corners
  /// are vertices of a mesh of num_vertices, and weights and targets are finite
  void validate(Eigen::Index num_vertices, const std::string& where) const;
};

}  // namespace mimic
