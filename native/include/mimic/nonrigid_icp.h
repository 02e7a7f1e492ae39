#pragma once
/// @file nonrigid_icp.h
/// Non-rigid ICP of a template onto a scan, with a stiffness schedule (after Amberg, Romdhani and
/// Vetter 2007, on displacements rather than per-vertex affine maps).
///
/// Each iteration matches every candidate vertex to its closest point on the scan, rejects bad
/// matches (too far, normals disagree, scan boundary), and solves for the displacement d from a
/// reference shape x_r (the template at rest) that minimises
///     Σ_matched |x_i − t_i|²  +  λ |L d|²  +  β Σ_landmarks |C_l x − p_l|²  +  δ |d − d_prev|²,
/// (plus an optional membrane term, see `tension`) where x = x_r + d, L is the template's
/// uniform Laplacian, t_i the match moved onto the scan's
/// tangent plane at the current x_i (so that vertices may slide along the surface), and C_l a
/// landmark's barycentric weights. λ falls stage by stage: the template first moves as a whole,
/// then follows finer detail. Unmatched vertices (holes, the back of the head) feel only the
/// smoothness term, so their displacement is the biharmonic interpolation of their matched
/// neighbours': nothing snaps or leaves a step.

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <string>
#include <vector>

#include "mimic/landmark_constraints.h"
#include "mimic/match_rejection.h"
#include "mimic/mesh_topology.h"
#include "mimic/triangle_bvh.h"
#include "mimic/types.h"

namespace mimic {

struct NonrigidIcpOptions {
  /// λ per stage, decreasing: from stiff enough that the generic head moves nearly as a whole,
  /// to loose enough that it follows the scan's detail. (These defaults are the `nicp` method's;
  /// a fit that starts closer, from the morphable model or a person's neutral, sets its own.)
  std::vector<double> stiffness{100.0, 30.0, 10.0, 3.0, 1.0};
  int iterations_per_stage = 4;
  /// β = landmark_weight · λ per landmark: the landmarks guide the stiff, coarse stages and fade
  /// as the fit follows the surface (a constraint much stronger than the smoothness around it
  /// would pull a spike, and fold the thin parts of the template near it).
  double landmark_weight = 1.0;
  /// The smoothness term is λ (|L d|² + tension · dᵀ L d): bending (biharmonic, which lets a
  /// linear stretch through for free) plus membrane tension (which resists stretching, so that
  /// a face's proportions are not carried over the crown or down the neck).
  double tension = 0.0;
  /// #V per-vertex factors on the bending term, or empty for 1 everywhere: larger on the
  /// template's sharp creases (mouth corners, eyelid rims), which keep their shape and move as
  /// a piece instead of folding.
  Eigen::VectorXd bending_weights;
  /// #V per-vertex factors on the tension (an edge gets the mean of its ends), or empty for 1
  /// everywhere: tension where the skin does not stretch with expressions (neck, crown) and
  /// none on the face.
  Eigen::VectorXd tension_weights;
  double point_to_plane = 0.9;  ///< 1 slides freely along the scan, 0 is point-to-point
  double proximity = 1e-3;      ///< δ, keeps the system definite where nothing else pins it
  RejectionOptions rejection{10.0, 60.0, true};
};

struct IcpIteration {
  double stiffness;
  Eigen::Index accepted, missing, too_far, normals_disagree, on_boundary;
  double rms_distance;  ///< of the accepted matches before the solve
  int factorised;       ///< 1 when this iteration factorised the system (a stage's first)
};

struct NonrigidIcpResult {
  Points vertices;           ///< #V by 3
  Mask matched;              ///< accepted in the last iteration
  Eigen::VectorXd distance;  ///< #V distance to the closest scan point at the end (NaN: none)
  double orientation = 1.0;  ///< −1 when the scan's triangles face inward
  std::vector<IcpIteration> iterations;
  Eigen::Index folded = 0;  ///< triangles folded against the reference at the end
};

class NonrigidIcp {
 public:
  /// Builds the template's topology and smoothness operator once.
  /// @param[in] num_vertices  #V of the template
  /// @param[in] triangles     #F by 3
  NonrigidIcp(Eigen::Index num_vertices, const TrianglesRef& triangles);

  /// @param[in] initial     #V by 3 starting shape (registered and warped template)
  /// @param[in] reference   #V by 3 shape whose displacement is kept smooth (the template at
  ///                        rest, so that folds of the starting shape are smoothed away), or
  ///                        empty to use `initial`
  /// @param[in] scan        the scan's BVH
  /// @param[in] landmarks   soft constraints (may be empty)
  /// @param[in] candidates  #V flags of vertices allowed to match the scan, or empty for all
  NonrigidIcpResult fit(const PointsRef& initial, const PointsRef& reference,
                        const TriangleBvh& scan, const LandmarkConstraints& landmarks,
                        const Mask& candidates, const NonrigidIcpOptions& options) const;

  const MeshTopology& topology() const { return topology_; }

 private:
  struct Problem;
  MeshTopology topology_;
  Eigen::SparseMatrix<double> laplacian_;    // L
  Eigen::SparseMatrix<double> bilaplacian_;  // LᵀL
};

}  // namespace mimic
