#pragma once
/// @file projection.h
/// Dense correspondence of template vertices on a scan (thesis 3.1.3 and beyond): cylindrical
/// projection, projection along vertex normals, closest points, and the rejection of bad matches.

#include <Eigen/Core>

#include "mimic/triangle_bvh.h"
#include "mimic/types.h"

namespace mimic {

/// The thesis's cylindrical projection: for each vertex, the line through it perpendicular to the
/// axis (a point and a direction, the head's vertical line through its centroid) is cast both
/// ways from the vertex, and the hit nearest to the vertex along that line wins. Vertices on the
/// axis get no hit.
/// @param[in] vertices  #V by 3
SurfaceHits cylindrical_projection(const TriangleBvh& scan, const PointsRef& vertices,
                                   const Eigen::Vector3d& axis_point,
                                   const Eigen::Vector3d& axis_direction,
                                   double max_distance = std::numeric_limits<double>::infinity());

/// The hit nearest to each vertex along its normal line (both ways).
/// @param[in] normals  #V by 3
SurfaceHits normal_projection(const TriangleBvh& scan, const PointsRef& vertices,
                              const PointsRef& normals,
                              double max_distance = std::numeric_limits<double>::infinity());

/// The closest surface points of the vertices that `which` flags (every vertex when it is
/// empty), searched for those alone; the other rows found nothing (SurfaceHits::none).
/// @param[in] vertices      #V by 3
/// @param[in] radius_hints  #V upper bounds on each distance (see TriangleBvh::closest_points),
///                          or empty
SurfaceHits closest_points_of(const TriangleBvh& scan, const PointsRef& vertices, const Mask& which,
                              double max_distance,
                              const Eigen::VectorXd& radius_hints = Eigen::VectorXd());

struct RejectionOptions {
  double max_distance = std::numeric_limits<double>::infinity();  ///< farther matches are rejected
  double max_normal_angle_deg = 180.0;  ///< larger angles between the normals are rejected
  bool reject_boundary = true;          ///< reject matches on the scan's boundary
};

struct MatchRejection {
  Mask accepted;             ///< #V
  Eigen::Index missing = 0;  ///< no hit at all
  Eigen::Index too_far = 0;
  Eigen::Index normals_disagree = 0;
  Eigen::Index on_boundary = 0;
};

/// +1 when the scan's normals point the same way as the template's at most matches, −1 when
/// they point the other way (a scan whose triangles are reversed); from hits within
/// `max_distance` of their vertex.
double scan_orientation(const SurfaceHits& hits, const PointsRef& vertex_normals,
                        double max_distance);

/// Accepts or rejects each match. Normals are compared after multiplying the scan's by
/// `orientation` (see scan_orientation). Each rejected match is counted under its first reason.
/// @param[in] vertex_normals  #V by 3 normals of the template at its current shape
/// @param[in] candidates      #V flags of vertices that may match, or empty for all
MatchRejection reject_matches(const SurfaceHits& hits, const PointsRef& vertex_normals,
                              double orientation, const RejectionOptions& options,
                              const Mask& candidates = Mask());

}  // namespace mimic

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
