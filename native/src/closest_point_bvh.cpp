#include "closest_point_bvh.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <type_traits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "mimic/distance_point_triangle.h"
#include "radix_sort.h"

namespace mimic::detail {

namespace {

constexpr float kHuge = 1e30f;

// Runs longer than this are built as tasks of their own, near the root.
constexpr int kTaskSize = 1 << 14;

}  // namespace

ClosestPointBvh::ClosestPointBvh(const Points& vertices, const Triangles& triangles)
    : wide_(lanes() == 8) {
  const Eigen::Index nf = triangles.rows();
  // Morton codes of the centroids, 10 bits per axis, over the bounding cube of the vertices:
  // it holds the centroids, and takes a pass over the vertices instead of one more over the
  // triangles' corners. (Vertices of no triangle may widen it, which coarsens the codes and so
  // the tree, but changes no result.)
  // Scratch arrays are left uninitialised (new T[n]): each is first written by the threads that
  // fill it, page by page, instead of being zeroed by one thread beforehand.
  const auto n = static_cast<size_t>(nf);
  float lo[3] = {kHuge, kHuge, kHuge}, hi[3] = {-kHuge, -kHuge, -kHuge};
#pragma omp parallel
  {
    float tlo[3] = {kHuge, kHuge, kHuge}, thi[3] = {-kHuge, -kHuge, -kHuge};
#pragma omp for schedule(static) nowait
    for (Eigen::Index v = 0; v < vertices.rows(); ++v) {
      for (int k = 0; k < 3; ++k) {
        const auto c = static_cast<float>(vertices(v, k));
        tlo[k] = std::min(tlo[k], c);
        thi[k] = std::max(thi[k], c);
      }
    }
#pragma omp critical
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], tlo[k]);
      hi[k] = std::max(hi[k], thi[k]);
    }
  }
  const float extent =
      std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], std::numeric_limits<float>::min()});
  const float scale = 1023.0f / extent;  // a product per axis below, not a division
  // (code, triangle) in one word, so that the sort moves both; the tree is built from it.
  std::unique_ptr<std::uint64_t[]> key(new std::uint64_t[n]), scratch(new std::uint64_t[n]);
#pragma omp parallel for schedule(static)
  for (Eigen::Index f = 0; f < nf; ++f) {
    std::uint32_t code = 0;
    for (int k = 0; k < 3; ++k) {
      const auto c =
          static_cast<float>((vertices(triangles(f, 0), k) + vertices(triangles(f, 1), k) +
                              vertices(triangles(f, 2), k)) /
                             3.0);
      const auto cell =
          static_cast<std::uint32_t>(std::clamp((c - lo[k]) * scale + 0.5f, 0.0f, 1023.0f));
      code |= morton_axis(cell) << k;
    }
    key[static_cast<size_t>(f)] = (std::uint64_t{code} << 32) | static_cast<std::uint32_t>(f);
  }
  // Sorted by the 30 code bits, 10 at a time.
  {
    std::uint64_t *sorted = key.get(), *spare = scratch.get();
    radix_sort(sorted, spare, n, 32, 3, 10);
    if (sorted != key.get()) key.swap(scratch);
  }
  scratch.reset();
  sorted_ = std::move(key);
  vertices_ = &vertices;
  triangles_ = &triangles;
  // Every inner node has at least two children, so there are fewer than nf of them, and each
  // thread holds at most one part-used batch of slots. Every packet holds a triangle; a leaf's
  // packets lie together, so a batch may end with up to kLeafPackets - 1 slots left unused.
  // Both arrays are left uninitialised, and only the slots used are touched: the nodes used are
  // a small part of the bound, and what is not used stays address space, never memory.
  const int threads = omp_get_max_threads();
  const size_t spare = static_cast<size_t>(kBatch) * static_cast<size_t>(threads) + 1;
  nodes_.reset(new Node[n + spare]);
  packets_.reset(new Packet[n + n / (kBatch - kLeafPackets + 1) + spare]);
  next_node_ = 1;
  next_packet_ = 0;
  batches_.assign(static_cast<size_t>(threads), Batch{});
#pragma omp parallel
#pragma omp single
  build(0, 0, static_cast<int>(nf), 0);
  sorted_.reset();
  vertices_ = nullptr;
  triangles_ = nullptr;
  batches_.clear();
}

ClosestPointBvh::Box ClosestPointBvh::make_leaf(int begin, int end, int& first, int& count) {
  // The run's triangles, four to a packet; the last packet's unused lanes keep id -1 and far
  // corners (no box includes them, and no search finds them).
  count = (end - begin + kLanes - 1) / kLanes;
  first = batches_[static_cast<size_t>(omp_get_thread_num())].packets.take(next_packet_, count);
  Packet* const pk = &packets_[static_cast<size_t>(first)];
  const double* const v = vertices_->data();  // both row-major
  const int* const tri = triangles_->data();
  Box box{{kHuge, kHuge, kHuge}, {-kHuge, -kHuge, -kHuge}};
  for (int i = begin; i < end; ++i) {
    Packet& t = pk[(i - begin) / kLanes];
    const int l = (i - begin) % kLanes, f = triangle_at(i);
    t.id[l] = f;
    for (int c = 0; c < 3; ++c) {
      const double* const corner = v + 3 * static_cast<std::ptrdiff_t>(tri[3 * f + c]);
      for (int k = 0; k < 3; ++k) {
        const auto x = static_cast<float>(corner[k]);
        t.corner[c][k][l] = x;
        box.lo[k] = std::min(box.lo[k], x);
        box.hi[k] = std::max(box.hi[k], x);
      }
    }
  }
  Packet& last = pk[count - 1];
  for (int l = end - begin - kLanes * (count - 1); l < kLanes; ++l) {
    last.id[l] = -1;
    for (auto& corner : last.corner) {
      for (auto& x : corner) x[l] = kHuge;
    }
  }
  return box;
}

int ClosestPointBvh::split(int begin, int end) const {
  // The first triangle whose code differs from the run's first in the highest bit that differs
  // across the run; the middle when the whole run shares one code.
  const std::uint32_t first = code_at(begin), last = code_at(end - 1);
  if (first == last) return begin + (end - begin) / 2;
  const int bit = 31 - __builtin_clz(first ^ last);
  const std::uint32_t prefix = first >> bit;
  int a = begin, b = end - 1;  // code a has the prefix, code b does not
  while (b - a > 1) {
    const int m = a + (b - a) / 2;
    (code_at(m) >> bit == prefix ? a : b) = m;
  }
  return b;
}

ClosestPointBvh::Box ClosestPointBvh::build(int node, int begin, int end, int depth) {
  // Up to four runs: the two halves, each split again when it is too long for a leaf.
  int bounds[kWidth + 1];
  int runs = 0;
  if (end - begin <= kLeaf) {
    bounds[runs++] = begin;  // a tree of a few triangles: one leaf under the root
  } else {
    const int m = split(begin, end);
    for (const auto& [b, e] : {std::pair{begin, m}, std::pair{m, end}}) {
      bounds[runs++] = b;
      if (e - b > kLeaf) bounds[runs++] = split(b, e);
    }
  }
  bounds[runs] = end;
  Node& nd = nodes_[static_cast<size_t>(node)];
  Box boxes[kWidth];
  for (int j = 0; j < runs; ++j) {
    const int b = bounds[j], e = bounds[j + 1];
    if (e - b <= kLeaf) {
      int first = 0, count = 0;
      boxes[j] = make_leaf(b, e, first, count);
      nd.child[j] = first;
      nd.count[j] = static_cast<std::uint8_t>(count);
      continue;
    }
    const int child = batches_[static_cast<size_t>(omp_get_thread_num())].nodes.take(next_node_, 1);
    nd.child[j] = child;
    nd.count[j] = 0;
    if (e - b > kTaskSize && depth < 8) {
#pragma omp task default(none) shared(boxes) firstprivate(j, child, b, e, depth)
      boxes[j] = build(child, b, e, depth + 1);
    } else {
      boxes[j] = build(child, b, e, depth + 1);
    }
  }
#pragma omp taskwait
  Box all{{kHuge, kHuge, kHuge}, {-kHuge, -kHuge, -kHuge}};
  for (int j = 0; j < kWidth; ++j) {
    const bool used = j < runs;
    if (!used) {
      nd.child[j] = -1;
      nd.count[j] = 0;
    }
    for (int k = 0; k < 3; ++k) {
      // An empty slot gets a box at infinity, which is never nearer than anything.
      nd.lo[k][j] = used ? boxes[j].lo[k] : kHuge;
      nd.hi[k][j] = used ? boxes[j].hi[k] : kHuge;
      if (used) {
        all.lo[k] = std::min(all.lo[k], boxes[j].lo[k]);
        all.hi[k] = std::max(all.hi[k], boxes[j].hi[k]);
      }
    }
  }
  return all;
}

namespace {

// Everything below that takes or returns a vector of floats is always inlined, so that each
// search compiles it for its own instruction set: a call between a function built for AVX2 and
// one built without would pass an 8-float vector differently (a crash, at -O0).
#define MIMIC_INLINE inline __attribute__((always_inline))

template <class V>
MIMIC_INLINE V dot(const V* u, const V* v) {
  return u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
}

template <class V>
MIMIC_INLINE void cross(const V* u, const V* v, V* out) {
  out[0] = u[1] * v[2] - u[2] * v[1];
  out[1] = u[2] * v[0] - u[0] * v[2];
  out[2] = u[0] * v[1] - u[1] * v[0];
}

template <class V>
MIMIC_INLINE V lane_min(V u, V v) {
  return u < v ? u : v;
}

template <class V>
MIMIC_INLINE V lane_max(V u, V v) {
  return u > v ? u : v;
}

// The squared distance from p to the segment from s along e, given p - s.
template <class V>
MIMIC_INLINE V segment_squared_distance(const V* e, const V* sp) {
  const V zero = {}, one = zero + 1.0f;
  const V ee = dot(e, e);
  V t = ee > zero ? dot(sp, e) / ee : zero;
  t = t < zero ? zero : t;
  t = t > one ? one : t;
  const V r[3] = {sp[0] - t * e[0], sp[1] - t * e[1], sp[2] - t * e[2]};
  return dot(r, r);
}

// The squared distances, in float, from (x, y, z) to the triangles (a, b, c) of each lane of V
// (4 or 8 floats), and the squared length of each one's longest edge. Each lane: the least of
// the distances to the three edges (the nearest point of a segment by its clamped parameter)
// and, when the point projects inside the triangle, to its plane. Inside is decided by the
// signs of n . (edge x (p - edge's start)), which round no worse than the coordinates do even
// for slivers. No branches: a degenerate triangle (n = 0) is its edges, and a zero edge its
// corner.
template <class V>
MIMIC_INLINE V squared_distances(const V* a, const V* b, const V* c, float x, float y, float z,
                                 V& longest2) {
  typedef int Mask __attribute__((vector_size(sizeof(V))));
  const V zero = {}, one = zero + 1.0f;
  const V ap[3] = {x - a[0], y - a[1], z - a[2]};
  const V bp[3] = {x - b[0], y - b[1], z - b[2]};
  const V cp[3] = {x - c[0], y - c[1], z - c[2]};
  const V ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  const V bc[3] = {c[0] - b[0], c[1] - b[1], c[2] - b[2]};
  const V ca[3] = {a[0] - c[0], a[1] - c[1], a[2] - c[2]};
  V n[3], side[3];
  cross(ab, bc, n);  // = (b - a) x (c - a)
  const V nn = dot(n, n);
  Mask inside = nn > zero;
  cross(ab, ap, side);
  inside &= dot(n, side) >= zero;
  cross(bc, bp, side);
  inside &= dot(n, side) >= zero;
  cross(ca, cp, side);
  inside &= dot(n, side) >= zero;
  const V h = dot(n, ap);
  const V plane = h * h / (inside ? nn : one);
  const V edges =
      lane_min(lane_min(segment_squared_distance(ab, ap), segment_squared_distance(bc, bp)),
               segment_squared_distance(ca, cp));
  longest2 = lane_max(lane_max(dot(ab, ab), dot(bc, bc)), dot(ca, ca));
  return inside ? lane_min(plane, edges) : edges;
}

// The least of a vector's lanes.
template <class V>
MIMIC_INLINE float least_lane(V v) {
  float m = v[0];
  for (int l = 1; l < static_cast<int>(sizeof(V) / sizeof(float)); ++l) m = std::min(m, v[l]);
  return m;
}

}  // namespace

template <int kPerTest>
MIMIC_INLINE double ClosestPointBvh::search(const Eigen::Vector3d& q, double max_d2, int& triangle,
                                            Eigen::Vector3d& weights) const {
  double best = max_d2;
  triangle = -1;
  struct Entry {
    int index;  // an inner node, or a leaf's first packet
    int count;  // 0 for an inner node, else the leaf's packets
    double d2;
  };
  // Depth-first: at most (width - 1) entries wait per level. Along any path a split by code
  // fixes at least one more of the 30 bits, and a split by position halves a run of one code,
  // so there are fewer than 30 + 31 levels.
  Entry stack[(kWidth - 1) * 64 + 1];
  int top = 0;
  stack[top++] = {0, 0, 0.0};
  const auto qx = static_cast<float>(q[0]), qy = static_cast<float>(q[1]),
             qz = static_cast<float>(q[2]);
  const float qnorm = std::abs(qx) + std::abs(qy) + std::abs(qz);
  const float slack = 1e-6f * qnorm + 1e-30f;
  double best_d = std::sqrt(best);
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.d2 >= best) continue;
    if (e.count > 0) {
      // The leaf's packets, kPerTest at a time: a vector of 4 x kPerTest lanes per axis of
      // each corner. A missing last packet is far corners, like a packet's unused lanes.
      static_assert(kPerTest == 1 || kPerTest == 2);
      using Wide = std::conditional_t<kPerTest == 1, Lanes, Lanes8>;
      for (int p = e.index; p < e.index + e.count; p += kPerTest) {
        const int here = std::min(kPerTest, e.index + e.count - p);
        const Packet* pk[kPerTest];
        for (int i = 0; i < kPerTest; ++i)
          pk[i] = &packets_[static_cast<size_t>(p + std::min(i, here - 1))];
        Wide corner[3][3];
        for (int c = 0; c < 3; ++c) {
          for (int k = 0; k < 3; ++k) {
            if constexpr (kPerTest == 1) {
              corner[c][k] = pk[0]->corner[c][k];
            } else {
              const Lanes far = {kHuge, kHuge, kHuge, kHuge};
              const Lanes second = here == 2 ? pk[1]->corner[c][k] : far;
              corner[c][k] =
                  __builtin_shufflevector(pk[0]->corner[c][k], second, 0, 1, 2, 3, 4, 5, 6, 7);
            }
          }
        }
        Wide longest2;
        const Wide d2 =
            squared_distances<Wide>(corner[0], corner[1], corner[2], qx, qy, qz, longest2);
        // Each float distance is within `tol` of the exact one (float rounds a difference by
        // 6e-8 of its size; tol is 67 times that of the coordinates, the distance and the
        // longest edge). So a lane may hold a point nearer than `best` only when its distance
        // less tol is below best's, and may be the nearest of the test only when within 2 tol
        // of the least. Those few lanes, a handful a query, are measured again in double, which
        // alone decides; the results are those of a search in double.
        const float dl = std::sqrt(least_lane(d2));
        const float tol = 4e-6f * (qnorm + dl + 2.0f * std::sqrt(-least_lane(-longest2))) + 1e-30f;
        if (static_cast<double>(dl) - tol >= best_d) continue;
        const double cut =
            std::min(static_cast<double>(dl) + 2.0 * tol, best_d + static_cast<double>(tol));
        const double cut2 = cut * cut;
        for (int l = 0; l < kLanes * here; ++l) {
          const Packet& t = *pk[l / kLanes];
          const int j = l % kLanes;
          if (!(static_cast<double>(d2[l]) <= cut2) || t.id[j] < 0) continue;
          const Eigen::Vector3d a(t.corner[0][0][j], t.corner[0][1][j], t.corner[0][2][j]);
          const Eigen::Vector3d b(t.corner[1][0][j], t.corner[1][1][j], t.corner[1][2][j]);
          const Eigen::Vector3d c(t.corner[2][0][j], t.corner[2][1][j], t.corner[2][2][j]);
          const Eigen::Vector3d w = closest_point_on_triangle(q, a, b, c);
          const double dx2 = (w[0] * a + w[1] * b + w[2] * c - q).squaredNorm();
          if (dx2 < best) {
            best = dx2;
            best_d = std::sqrt(dx2);
            triangle = t.id[j];
            weights = w;
          }
        }
      }
      continue;
    }
    const Node& n = nodes_[static_cast<size_t>(e.index)];
    // Squared distances to the children's boxes, in float. The boxes are exact (the corners are
    // floats); `slack` covers the rounding of q and of the differences, and the factor below
    // that of the squares, so that no box that may hold a nearer point is pruned.
    alignas(16) float d[kWidth];
#if defined(__SSE2__)
    {
      const __m128 zero = _mm_setzero_ps(), s = _mm_set1_ps(slack);
      __m128 sum = zero;
      const float qs[3] = {qx, qy, qz};
      for (int k = 0; k < 3; ++k) {
        const __m128 qk = _mm_set1_ps(qs[k]);
        const __m128 below = _mm_sub_ps(_mm_sub_ps(_mm_loadu_ps(n.lo[k]), qk), s);
        const __m128 above = _mm_sub_ps(_mm_sub_ps(qk, _mm_loadu_ps(n.hi[k])), s);
        const __m128 dk = _mm_max_ps(_mm_max_ps(below, above), zero);
        sum = _mm_add_ps(sum, _mm_mul_ps(dk, dk));
      }
      _mm_store_ps(d, sum);
    }
#else
    for (int i = 0; i < kWidth; ++i) {
      const float dx = std::max({n.lo[0][i] - qx - slack, 0.0f, qx - n.hi[0][i] - slack});
      const float dy = std::max({n.lo[1][i] - qy - slack, 0.0f, qy - n.hi[1][i] - slack});
      const float dz = std::max({n.lo[2][i] - qz - slack, 0.0f, qz - n.hi[2][i] - slack});
      d[i] = dx * dx + dy * dy + dz * dz;
    }
#endif
    // Push the farther children first, so that the nearest is searched first and shrinks
    // `best` early: a five-comparator sorting network on (distance, child).
    int idx[kWidth] = {0, 1, 2, 3};
    auto order = [&](int a, int b) {
      if (d[idx[a]] < d[idx[b]]) std::swap(idx[a], idx[b]);
    };
    order(0, 1);
    order(2, 3);
    order(0, 2);
    order(1, 3);
    order(1, 2);
    for (int j : idx) {
      const double dj = static_cast<double>(d[j]) * (1.0 - 1e-5);
      if (n.child[j] >= 0 && dj < best) stack[top++] = {n.child[j], n.count[j], dj};
    }
  }
  return best;
}

double ClosestPointBvh::closest_narrow(const Eigen::Vector3d& q, double max_d2, int& triangle,
                                       Eigen::Vector3d& weights) const {
  return search<1>(q, max_d2, triangle, weights);
}

#if defined(MIMIC_WIDE_SEARCH)
// The same search, compiled for AVX2 (without FMA, so that every operation rounds as the
// narrow one's does), measuring two packets per test.
__attribute__((target("avx2"))) double ClosestPointBvh::closest_wide(
    const Eigen::Vector3d& q, double max_d2, int& triangle, Eigen::Vector3d& weights) const {
  return search<2>(q, max_d2, triangle, weights);
}
#endif

double ClosestPointBvh::closest(const Eigen::Vector3d& q, double max_d2, int& triangle,
                                Eigen::Vector3d& weights) const {
#if defined(MIMIC_WIDE_SEARCH)
  if (wide_) return closest_wide(q, max_d2, triangle, weights);
#endif
  return closest_narrow(q, max_d2, triangle, weights);
}

int ClosestPointBvh::lanes() {
#if defined(MIMIC_WIDE_SEARCH)
  if (__builtin_cpu_supports("avx2") && std::getenv("MIMIC_NO_AVX2") == nullptr) return 8;
#endif
  return 4;
}

}  // namespace mimic::detail
