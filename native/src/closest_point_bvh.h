#pragma once
// A bounding volume hierarchy for closest-point queries on triangles. Built in linear time after
// a radix sort of the triangles' centroids along a Morton curve: each node splits its run of
// triangles where the Morton codes' highest differing bit changes (the split a linear BVH
// makes), twice, so that it has up to four children. Nodes and triangles lie in two flat arrays
// in curve order, each triangle with its corners in float beside its id. Traversal visits the
// nearest child first and prunes by box distance, so that a query far from the surface costs
// about as little as a near one. Private to triangle_bvh.cpp.

#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include "mimic/types.h"

namespace mimic::detail {

class ClosestPointBvh {
 public:
  static constexpr int kWidth = 4;  // children per node
  static constexpr int kLeaf = 8;   // at most this many triangles in a leaf

  /// @pre vertices finite; triangles index into vertices; at least one triangle
  ClosestPointBvh(const Points& vertices, const Triangles& triangles);

  /// The closest point of the surface to q within sqrt(max_d2): its triangle (or -1) and the
  /// barycentric weights of its corners. Returns the squared distance (max_d2 when none).
  double closest(const Eigen::Vector3d& q, double max_d2, int& triangle,
                 Eigen::Vector3d& weights) const;

 private:
  struct Triangle {
    float corner[3][3];
    int id;
  };
  struct Node {
    float lo[3][kWidth], hi[3][kWidth];  // per axis, per child: one SSE load each
    int child[kWidth];                   // an inner node, or a leaf's first triangle; -1: none
    std::uint8_t count[kWidth];          // 0 for an inner node, else the leaf's triangles
  };
  struct Box {
    float lo[3], hi[3];
  };

  Box leaf_box(int begin, int end) const;
  int split(int begin, int end) const;
  Box build(int node, int begin, int end, int depth);

  std::unique_ptr<Triangle[]> triangles_;  // in Morton order
  std::unique_ptr<std::uint32_t[]> codes_;   // theirs, while the tree is built
  std::unique_ptr<Node[]> nodes_;  // nodes_[0] is the root
  std::atomic<int> next_node_{1};
  static constexpr int kBatch = 64;
  struct alignas(64) Batch {  // one per thread, a cache line each
    int next = 0, end = 0;
  };
  std::vector<Batch> batches_;
};

}  // namespace mimic::detail
