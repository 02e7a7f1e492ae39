#pragma once
// A bounding volume hierarchy for closest-point queries on triangles: built by Embree's fast
// (Morton) builder through its callback API, traversed here nearest child first with pruning
// by box distance, so that a query far from the surface costs about as little as a near one.
// Private to triangle_bvh.cpp.

#include <embree3/rtcore.h>

#include <Eigen/Core>
#include <vector>

#include "mimic/types.h"

namespace mimic::detail {

class ClosestPointBvh {
 public:
  /// @pre device valid; vertices and triangles outlive this object
  ClosestPointBvh(RTCDevice device, const Points& vertices, const Triangles& triangles);
  ~ClosestPointBvh();
  ClosestPointBvh(const ClosestPointBvh&) = delete;
  ClosestPointBvh& operator=(const ClosestPointBvh&) = delete;

  /// The closest point of the surface to q within sqrt(max_d2): its triangle (or -1) and the
  /// barycentric weights of its corners. Returns the squared distance (max_d2 when none).
  double closest(const Eigen::Vector3d& q, double max_d2, int& triangle,
                 Eigen::Vector3d& weights) const;

  struct Node;

 private:
  const Points& vertices_;
  const Triangles& triangles_;
  RTCBVH bvh_ = nullptr;
  Node* root_ = nullptr;
  float root_lo_[3], root_hi_[3];
};

}  // namespace mimic::detail
