#pragma once
/// @file match_rejection.h
/// Which correspondences of template vertices on a scan to trust: too far, normals that disagree,
/// on the scan's boundary; and which way the scan's normals point.

#include <Eigen/Core>
#include <limits>

#include "mimic/triangle_bvh.h"
#include "mimic/types.h"

namespace mimic {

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
