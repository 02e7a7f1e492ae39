#include "closest_point_bvh.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "mimic/errors.h"
#include "mimic/triangle_bvh.h"

namespace mimic::detail {

// A node is either inner (two children with their boxes) or a leaf (a few triangles).
struct ClosestPointBvh::Node {
  bool leaf;
};

namespace {

constexpr int kWidth = 4;

struct Inner : ClosestPointBvh::Node {
  float lo[3][kWidth], hi[3][kWidth];  // per axis, per child: a layout the compiler vectorises
  ClosestPointBvh::Node* child[kWidth];
};

// A leaf keeps its triangles' corners (in float) beside their ids, so that a query reads one
// contiguous block instead of chasing indices into the vertex array.
struct LeafTriangle {
  int id;
  float corner[3][3];
};

struct Leaf : ClosestPointBvh::Node {
  int count;
  LeafTriangle tri[1];  // `count` entries follow in the same allocation
};

struct BuildContext {
  const Points* vertices;
  const Triangles* triangles;
};

void* create_node(RTCThreadLocalAllocator alloc, unsigned int, void*) {
  auto* n = static_cast<Inner*>(rtcThreadLocalAlloc(alloc, sizeof(Inner), 16));
  n->leaf = false;
  return n;
}

void set_children(void* node, void** children, unsigned int count, void*) {
  auto* n = static_cast<Inner*>(node);
  for (unsigned int i = 0; i < kWidth; ++i) {
    n->child[i] = i < count ? static_cast<ClosestPointBvh::Node*>(children[i]) : nullptr;
  }
}

void set_bounds(void* node, const RTCBounds** bounds, unsigned int count, void*) {
  auto* n = static_cast<Inner*>(node);
  for (unsigned int i = 0; i < kWidth; ++i) {
    // An empty slot gets an inverted box, which is never nearer than anything.
    const bool used = i < count;
    n->lo[0][i] = used ? bounds[i]->lower_x : 1e30f;
    n->lo[1][i] = used ? bounds[i]->lower_y : 1e30f;
    n->lo[2][i] = used ? bounds[i]->lower_z : 1e30f;
    n->hi[0][i] = used ? bounds[i]->upper_x : 1e30f;
    n->hi[1][i] = used ? bounds[i]->upper_y : 1e30f;
    n->hi[2][i] = used ? bounds[i]->upper_z : 1e30f;
  }
}

void* create_leaf(RTCThreadLocalAllocator alloc, const RTCBuildPrimitive* prims, size_t count,
                  void* user) {
  const auto* ctx = static_cast<const BuildContext*>(user);
  auto* l = static_cast<Leaf*>(rtcThreadLocalAlloc(
      alloc, sizeof(Leaf) + (count > 0 ? count - 1 : 0) * sizeof(LeafTriangle), 16));
  l->leaf = true;
  l->count = static_cast<int>(count);
  for (size_t i = 0; i < count; ++i) {
    const int t = static_cast<int>(prims[i].primID);
    l->tri[i].id = t;
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < 3; ++k) {
        l->tri[i].corner[c][k] = static_cast<float>((*ctx->vertices)((*ctx->triangles)(t, c), k));
      }
    }
  }
  return l;
}

// Squared distance from q to a box (0 inside); the float box is widened by its rounding.
inline double box_distance2(const Eigen::Vector3d& q, const float* lo, const float* hi) {
  double d2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double a = lo[k], b = hi[k];
    const double slack = 1e-6 * (std::abs(a) + std::abs(b)) + 1e-12;
    if (q[k] < a - slack) {
      d2 += (a - slack - q[k]) * (a - slack - q[k]);
    } else if (q[k] > b + slack) {
      d2 += (q[k] - b - slack) * (q[k] - b - slack);
    }
  }
  return d2;
}

}  // namespace

ClosestPointBvh::ClosestPointBvh(RTCDevice device, const Points& vertices,
                                 const Triangles& triangles)
    : vertices_(vertices), triangles_(triangles) {
  const Eigen::Index nf = triangles.rows();
  std::vector<RTCBuildPrimitive> prims(static_cast<size_t>(nf));
  float lo[3] = {std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
                 std::numeric_limits<float>::max()};
  float hi[3] = {-lo[0], -lo[1], -lo[2]};
#pragma omp parallel
  {
    float tlo[3] = {lo[0], lo[1], lo[2]}, thi[3] = {hi[0], hi[1], hi[2]};
#pragma omp for schedule(static) nowait
    for (Eigen::Index f = 0; f < nf; ++f) {
      RTCBuildPrimitive& p = prims[static_cast<size_t>(f)];
      float b[2][3];
      for (int k = 0; k < 3; ++k) {
        const double x0 = vertices(triangles(f, 0), k), x1 = vertices(triangles(f, 1), k),
                     x2 = vertices(triangles(f, 2), k);
        b[0][k] = std::nextafter(static_cast<float>(std::min({x0, x1, x2})),
                                 -std::numeric_limits<float>::infinity());
        b[1][k] = std::nextafter(static_cast<float>(std::max({x0, x1, x2})),
                                 std::numeric_limits<float>::infinity());
        tlo[k] = std::min(tlo[k], b[0][k]);
        thi[k] = std::max(thi[k], b[1][k]);
      }
      p.lower_x = b[0][0];
      p.lower_y = b[0][1];
      p.lower_z = b[0][2];
      p.upper_x = b[1][0];
      p.upper_y = b[1][1];
      p.upper_z = b[1][2];
      p.geomID = 0;
      p.primID = static_cast<unsigned>(f);
    }
#pragma omp critical
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], tlo[k]);
      hi[k] = std::max(hi[k], thi[k]);
    }
  }
  std::copy(lo, lo + 3, root_lo_);
  std::copy(hi, hi + 3, root_hi_);
  bvh_ = rtcNewBVH(device);
  RTCBuildArguments args = rtcDefaultBuildArguments();
  // The Morton builder: several times faster to build than binned SAH, and its trees answer
  // closest-point queries about as fast here (measured on a 810k-triangle scan).
  args.buildQuality = RTC_BUILD_QUALITY_LOW;
  args.maxBranchingFactor = kWidth;
  args.maxDepth = 64;
  args.maxLeafSize = 4;
  args.bvh = bvh_;
  args.primitives = prims.data();
  args.primitiveCount = prims.size();
  args.primitiveArrayCapacity = prims.size();
  args.createNode = create_node;
  args.setNodeChildren = set_children;
  args.setNodeBounds = set_bounds;
  args.createLeaf = create_leaf;
  BuildContext ctx{&vertices, &triangles};
  args.userPtr = &ctx;
  root_ = static_cast<Node*>(rtcBuildBVH(&args));
  if (!root_) throw SolverError("TriangleBvh: Embree could not build the closest-point BVH");
}

ClosestPointBvh::~ClosestPointBvh() {
  if (bvh_) rtcReleaseBVH(bvh_);
}

double ClosestPointBvh::closest(const Eigen::Vector3d& q, double max_d2, int& triangle,
                                Eigen::Vector3d& weights) const {
  double best = max_d2;
  triangle = -1;
  if (box_distance2(q, root_lo_, root_hi_) >= best) return best;
  struct Entry {
    const Node* node;
    double d2;
  };
  Entry stack[3 * 64 + 4];  // depth-first: at most (width - 1) per level, plus one
  int top = 0;
  stack[top++] = {root_, 0.0};
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.d2 >= best) continue;
    if (e.node->leaf) {
      const auto* l = static_cast<const Leaf*>(e.node);
      for (int i = 0; i < l->count; ++i) {
        const LeafTriangle& lt = l->tri[i];
        const Eigen::Vector3d a(lt.corner[0][0], lt.corner[0][1], lt.corner[0][2]);
        const Eigen::Vector3d b(lt.corner[1][0], lt.corner[1][1], lt.corner[1][2]);
        const Eigen::Vector3d c(lt.corner[2][0], lt.corner[2][1], lt.corner[2][2]);
        const Eigen::Vector3d w = closest_point_on_triangle(q, a, b, c);
        const double d2 = (w[0] * a + w[1] * b + w[2] * c - q).squaredNorm();
        if (d2 < best) {
          best = d2;
          triangle = lt.id;
          weights = w;
        }
      }
      continue;
    }
    const auto* n = static_cast<const Inner*>(e.node);
    // Squared distances to the children's boxes, in float (the boxes were rounded outward).
    const float qx = static_cast<float>(q[0]), qy = static_cast<float>(q[1]),
                qz = static_cast<float>(q[2]);
    float d[kWidth];
    for (int i = 0; i < kWidth; ++i) {
      const float dx = std::max({n->lo[0][i] - qx, 0.0f, qx - n->hi[0][i]});
      const float dy = std::max({n->lo[1][i] - qy, 0.0f, qy - n->hi[1][i]});
      const float dz = std::max({n->lo[2][i] - qz, 0.0f, qz - n->hi[2][i]});
      d[i] = dx * dx + dy * dy + dz * dz;
    }
    // Push the farther children first, so that the nearest is searched first and shrinks
    // `best` early. A child is kept unless its box is surely beyond `best`.
    // Farthest first: a five-comparator sorting network on (distance, child).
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
      if (n->child[j] && dj < best) stack[top++] = {n->child[j], dj};
    }
  }
  return best;
}

}  // namespace mimic::detail
