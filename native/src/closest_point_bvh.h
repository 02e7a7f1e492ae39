#pragma once
// A bounding volume hierarchy for closest-point queries on triangles. Built in linear time after
// a radix sort of the triangles' centroids along a Morton curve: each node splits its run of
// triangles where the Morton codes' highest differing bit changes (the split a linear BVH
// makes), twice, so that it has up to four children. A leaf's triangles are stored four to a
// packet, their corners in float axis by axis, so that a query is measured against four at
// once in SIMD (SSE), or against two packets at once where the processor has AVX2. Nodes and
// packets lie in two flat arrays in curve order. Traversal visits the nearest child first and
// prunes by box distance, so that a query far from the surface costs about as little as a near
// one. Private to triangle_bvh.cpp.

#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include "mimic/types.h"

// The search that measures eight triangles at once: x86-64 compilers that take per-function
// instruction sets.
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define MIMIC_WIDE_SEARCH 1
#endif

namespace mimic::detail {

class ClosestPointBvh {
 public:
  static constexpr int kWidth = 4;  // children per node
  static constexpr int kLanes = 4;  // triangles per packet
  static constexpr int kLeaf = 16;  // at most this many triangles in a leaf: two AVX2 tests
  static constexpr int kLeafPackets = (kLeaf + kLanes - 1) / kLanes;

  /// @pre vertices finite; triangles index into vertices; at least one triangle
  ClosestPointBvh(const Points& vertices, const Triangles& triangles);

  /// Triangles measured at once: 8 where the processor has AVX2 (and MIMIC_NO_AVX2 is not set),
  /// else 4.
  static int lanes();

  /// The closest point of the surface to q within sqrt(max_d2): its triangle (or -1) and the
  /// barycentric weights of its corners. Returns the squared distance (max_d2 when none).
  double closest(const Eigen::Vector3d& q, double max_d2, int& triangle,
                 Eigen::Vector3d& weights) const;

 private:
  typedef float Lanes __attribute__((vector_size(16)));   // one value of each triangle
  typedef float Lanes8 __attribute__((vector_size(32)));  // of each of two packets
  struct Packet {
    Lanes corner[3][3];  // [corner][axis]
    int id[kLanes];      // -1 in a packet's unused lanes (the last packet's)
  };
  struct Node {
    float lo[3][kWidth], hi[3][kWidth];  // per axis, per child: one SSE load each
    int child[kWidth];                   // an inner node, or a leaf's first packet; -1: none
    std::uint8_t count[kWidth];          // 0 for an inner node, else the leaf's packets
  };
  struct Box {
    float lo[3], hi[3];
  };

  /// closest() measuring kPerTest packets at a time; compiled by the two below.
  template <int kPerTest>
  double search(const Eigen::Vector3d& q, double max_d2, int& triangle,
                Eigen::Vector3d& weights) const;
  double closest_narrow(const Eigen::Vector3d& q, double max_d2, int& triangle,
                        Eigen::Vector3d& weights) const;
#if defined(MIMIC_WIDE_SEARCH)
  double closest_wide(const Eigen::Vector3d& q, double max_d2, int& triangle,
                      Eigen::Vector3d& weights) const;
#endif
  /// A leaf of the run [begin, end) of sorted triangles: its packets, and their box.
  Box make_leaf(int begin, int end, int& first, int& count);
  int split(int begin, int end) const;
  Box build(int node, int begin, int end, int depth);

  bool wide_ = false;                  // closest() takes closest_wide()
  std::unique_ptr<Packet[]> packets_;  // in the leaves' order
  // While the tree is built: the triangles in Morton order, each (code << 32 | triangle), and
  // the mesh.
  std::unique_ptr<std::uint64_t[]> sorted_;
  std::uint32_t code_at(int i) const { return static_cast<std::uint32_t>(sorted_[i] >> 32); }
  int triangle_at(int i) const { return static_cast<int>(sorted_[i] & 0xffffffffu); }
  const Points* vertices_ = nullptr;
  const Triangles* triangles_ = nullptr;
  std::unique_ptr<Node[]> nodes_;  // nodes_[0] is the root
  std::atomic<int> next_node_{1}, next_packet_{0};
  // Slots of the node and packet arrays come from their shared counters a batch at a time: one
  // atomic add per kBatch slots instead of one per slot, and a thread's slots lie together.
  static constexpr int kBatch = 64;
  struct Slots {
    int next = 0, end = 0;
    /// The first of `count` consecutive slots, from this batch or a new one of `counter`'s.
    int take(std::atomic<int>& counter, int count) {
      if (end - next < count) {
        next = counter.fetch_add(kBatch, std::memory_order_relaxed);
        end = next + kBatch;
      }
      next += count;
      return next - count;
    }
  };
  struct alignas(64) Batch {  // one per thread, a cache line each
    Slots nodes, packets;
  };
  std::vector<Batch> batches_;
};

}  // namespace mimic::detail
