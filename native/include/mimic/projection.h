#pragma once
/// @file projection.h
/// Dense correspondence of template vertices on a scan (thesis 3.1.3 and beyond): cylindrical
/// projection, projection along vertex normals, and closest points.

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

}  // namespace mimic
