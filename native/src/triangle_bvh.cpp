#include "mimic/triangle_bvh.h"

#include <embree3/rtcore.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <string>

#include "closest_point_bvh.h"
#include "embree_scene.h"
#include "mimic/errors.h"
#include "mimic/mesh_boundary.h"
#include "mimic/normals.h"
#include "radix_sort.h"

namespace mimic {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Möller–Trumbore in double: the exact t and barycentric weights (u, v of corners 1 and 2) of
// the ray through a triangle that Embree, tracing in float, found.
bool intersect_exact(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& a,
                     const Eigen::Vector3d& b, const Eigen::Vector3d& c, double& t, double& u,
                     double& v) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a, p = d.cross(e2);
  const double det = e1.dot(p);
  if (!(std::abs(det) > 0.0)) return false;
  const Eigen::Vector3d s = o - a, q = s.cross(e1);
  u = s.dot(p) / det;
  v = d.dot(q) / det;
  t = e2.dot(q) / det;
  // Embree's hit may lie a hair outside the exact triangle: clamp into it.
  u = std::clamp(u, 0.0, 1.0);
  v = std::clamp(v, 0.0, 1.0 - u);
  return true;
}

// An order of the queries in which neighbours in space are neighbours in time: a radix sort
// by the Morton code of a 64^3 grid over their bounding box (18 of the curve's 30 bits). Coherent
// queries traverse the BVH through warm caches, markedly faster for a mesh's vertices.
std::vector<Eigen::Index> spatial_order(const PointsRef& q) {
  const Eigen::Index n = q.rows();
  std::vector<Eigen::Index> order(static_cast<size_t>(n));
  if (n < 4096 || n > std::numeric_limits<std::uint32_t>::max()) {
    for (Eigen::Index i = 0; i < n; ++i) order[static_cast<size_t>(i)] = i;
    return order;
  }
  const Eigen::RowVector3d lo = q.colwise().minCoeff();
  const double extent = std::max((q.colwise().maxCoeff() - lo).maxCoeff(), 1e-300);
  constexpr int kBits = 6;
  const double scale = ((1 << kBits) - 1) / extent;
  // (code << 32 | query) in one word, so that the sort moves both.
  std::unique_ptr<std::uint64_t[]> key(new std::uint64_t[static_cast<size_t>(n)]);
  std::unique_ptr<std::uint64_t[]> scratch(new std::uint64_t[static_cast<size_t>(n)]);
#pragma omp parallel for schedule(static)
  for (Eigen::Index i = 0; i < n; ++i) {
    std::uint32_t code = 0;
    for (int d = 0; d < 3; ++d) {
      const auto c = static_cast<std::uint32_t>(
          std::clamp((q(i, d) - lo[d]) * scale + 0.5, 0.0, static_cast<double>((1 << kBits) - 1)));
      code |= detail::morton_axis(c) << d;
    }
    key[static_cast<size_t>(i)] = std::uint64_t{code} << 32 | static_cast<std::uint64_t>(i);
  }
  std::uint64_t *sorted = key.get(), *spare = scratch.get();
  detail::radix_sort(sorted, spare, static_cast<size_t>(n), 32, 2, 3 * kBits / 2);
#pragma omp parallel for schedule(static)
  for (Eigen::Index k = 0; k < n; ++k) {
    order[static_cast<size_t>(k)] = static_cast<Eigen::Index>(sorted[k] & 0xffffffffu);
  }
  return order;
}

// A hint that the line holding p will be read soon.
inline void prefetch(const void* p) { __builtin_prefetch(p, 0, 3); }

}  // namespace

struct TriangleBvh::Scene {
  RTCScene scene = nullptr;                         // for rays (Embree)
  std::unique_ptr<detail::ClosestPointBvh> points;  // for closest points (our own)
  std::once_flag scene_once, points_once;
  ~Scene() {
    points.reset();
    if (scene) rtcReleaseScene(scene);
  }
};

SurfaceHits SurfaceHits::none(Eigen::Index n) {
  SurfaceHits h;
  h.points.setConstant(n, 3, kNaN);
  h.triangle.setConstant(n, -1);
  h.barycentric.setConstant(n, 3, kNaN);
  h.distance.setConstant(n, kNaN);
  h.normals.setConstant(n, 3, kNaN);
  h.on_boundary.setConstant(n, false);
  return h;
}

void SurfaceHits::set_row(Eigen::Index to, const SurfaceHits& other, Eigen::Index from) {
  points.row(to) = other.points.row(from);
  triangle[to] = other.triangle[from];
  barycentric.row(to) = other.barycentric.row(from);
  distance[to] = other.distance[from];
  normals.row(to) = other.normals.row(from);
  on_boundary[to] = other.on_boundary[from];
}

TriangleBvh::TriangleBvh(const PointsRef& vertices, const TrianglesRef& triangles)
    : scene_(std::make_unique<Scene>()) {
  const std::string where = "TriangleBvh";
  if (triangles.rows() == 0) throw InvalidInput(where + ": the mesh has no triangles");
  if (vertices.rows() == 0) throw InvalidInput(where + ": the mesh has no vertices");
  // First the copies with their checks, two serial jobs side by side (an exception may not
  // leave a section: each check's result waits for the sections' end) ...
  bool finite = true, indices_valid = true;
#pragma omp parallel sections
  {
#pragma omp section
    {
      vertices_ = vertices;
      finite = vertices_.allFinite();
    }
#pragma omp section
    {
      triangles_ = triangles;
      indices_valid = triangles_.minCoeff() >= 0 && triangles_.maxCoeff() < vertices.rows();
    }
  }
  if (!finite) detail::require_finite(vertices_, where, "vertices");  // throws its message
  detail::require_coordinates(vertices_, where, "vertices");
  if (!indices_valid) {
    throw InvalidInput(where + ": a triangle refers to a vertex outside [0, " +
                       std::to_string(vertices.rows()) + ")");
  }
  // ... then the boundary and the vertex normals, each on every thread.
  find_boundary(vertices_.rows(), triangles_, boundary_edge_bits_, boundary_vertex_);
  normals_ = mimic::vertex_normals(vertices_, triangles_);
}

void TriangleBvh::prepare(bool closest_points, bool rays) const {
  if (closest_points) point_bvh();
  if (rays) ray_scene();
}

const TriangleBvh::Scene& TriangleBvh::ray_scene() const {
  std::call_once(scene_->scene_once, [this] {
    scene_->scene = detail::embree_triangle_scene(detail::embree_device(), vertices_, triangles_);
  });
  return *scene_;
}

const TriangleBvh::Scene& TriangleBvh::point_bvh() const {
  std::call_once(scene_->points_once, [this] {
    scene_->points = std::make_unique<detail::ClosestPointBvh>(vertices_, triangles_);
  });
  return *scene_;
}

TriangleBvh::~TriangleBvh() = default;

void TriangleBvh::fill(SurfaceHits& hits, Eigen::Index q, int triangle, const Eigen::Vector3d& w,
                       double distance) const {
  if (triangle < 0) {
    hits.points.row(q).setConstant(kNaN);
    hits.barycentric.row(q).setConstant(kNaN);
    hits.normals.row(q).setConstant(kNaN);
    hits.triangle[q] = -1;
    hits.distance[q] = kNaN;
    hits.on_boundary[q] = false;
    return;
  }
  const auto& tri = triangles_;
  Eigen::RowVector3d p = Eigen::RowVector3d::Zero(), n = Eigen::RowVector3d::Zero();
  for (int k = 0; k < 3; ++k) {
    p += w[k] * vertices_.row(tri(triangle, k));
    n += w[k] * normals_.row(tri(triangle, k));
  }
  const double len = n.norm();
  hits.points.row(q) = p;
  hits.barycentric.row(q) = w.transpose();
  hits.normals.row(q) = len > 0.0 ? Eigen::RowVector3d(n / len) : n;
  hits.triangle[q] = triangle;
  hits.distance[q] = distance;
  // On a boundary when the point lies on a boundary edge (its opposite weight is 0) or at a
  // corner that is a boundary vertex.
  const unsigned char bits = boundary_edge_bits_[static_cast<size_t>(triangle)];
  bool boundary = false;
  for (int k = 0; k < 3; ++k) {
    const int opposite = (k + 2) % 3;  // edge (k, k+1) is opposite corner k+2
    if ((bits & (1u << k)) && w[opposite] == 0.0) boundary = true;
    if (w[k] == 1.0 && boundary_vertex_[static_cast<size_t>(tri(triangle, k))]) {
      boundary = true;
    }
  }
  hits.on_boundary[q] = boundary;
}

namespace {

SurfaceHits allocate(Eigen::Index n) {
  SurfaceHits h;
  h.points.resize(n, 3);
  h.triangle.resize(n);
  h.barycentric.resize(n, 3);
  h.distance.resize(n);
  h.normals.resize(n, 3);
  h.on_boundary.resize(n);
  return h;
}

}  // namespace

SurfaceHits TriangleBvh::ray_cast(const PointsRef& origins, const PointsRef& directions,
                                  bool both_directions, double max_distance) const {
  const std::string where = "TriangleBvh::ray_cast";
  if (origins.rows() != directions.rows()) {
    throw InvalidInput(where + ": " + std::to_string(origins.rows()) + " origins but " +
                       std::to_string(directions.rows()) + " directions");
  }
  detail::require_coordinates(origins, where, "origins");
  detail::require_finite(directions, where, "directions");
  if (!(max_distance > 0.0)) throw InvalidInput(where + ": max_distance must be positive");
  const Eigen::Index n = origins.rows();
  SurfaceHits hits = allocate(n);
  const float tfar = std::isfinite(max_distance) ? static_cast<float>(max_distance)
                                                 : std::numeric_limits<float>::infinity();
  RTCScene scene = ray_scene().scene;
  const std::vector<Eigen::Index> order = spatial_order(origins);
  // Packets of kPacket rays from neighbours in the spatial order: nearby, nearly parallel rays
  // that Embree traces together, faster than one ray at a time (docs/architecture.md).
  constexpr int kPacket = 8;
  const Eigen::Index packets = (n + kPacket - 1) / kPacket;
#pragma omp parallel for schedule(dynamic, 32)
  for (Eigen::Index pk = 0; pk < packets; ++pk) {
    Eigen::Index index[kPacket];
    Eigen::Vector3d o[kPacket], d[kPacket];
    alignas(32) int valid[kPacket];
    for (int l = 0; l < kPacket; ++l) {
      const Eigen::Index k = pk * kPacket + l;
      index[l] = k < n ? order[static_cast<size_t>(k)] : -1;
      valid[l] = 0;
      if (index[l] < 0) continue;
      o[l] = origins.row(index[l]).transpose();
      // Scaled before the norm, so that no finite direction overflows to a zero one.
      const double big = directions.row(index[l]).cwiseAbs().maxCoeff();
      if (!(big > 0.0)) continue;
      d[l] = (directions.row(index[l]).transpose() / big).normalized();
      valid[l] = -1;
    }
    int best[kPacket];
    double best_t[kPacket], bu[kPacket], bv[kPacket];
    for (int l = 0; l < kPacket; ++l) {
      best[l] = -1;
      best_t[l] = std::numeric_limits<double>::infinity();
      bu[l] = bv[l] = 0.0;
    }
    for (int pass = 0; pass < (both_directions ? 2 : 1); ++pass) {
      const double sign = pass == 0 ? 1.0 : -1.0;
      RTCIntersectContext context;
      rtcInitIntersectContext(&context);
      alignas(32) RTCRayHit8 rh;
      for (int l = 0; l < kPacket; ++l) {
        const bool on = valid[l] != 0;
        rh.ray.org_x[l] = on ? static_cast<float>(o[l][0]) : 0.0f;
        rh.ray.org_y[l] = on ? static_cast<float>(o[l][1]) : 0.0f;
        rh.ray.org_z[l] = on ? static_cast<float>(o[l][2]) : 0.0f;
        rh.ray.dir_x[l] = on ? static_cast<float>(sign * d[l][0]) : 0.0f;
        rh.ray.dir_y[l] = on ? static_cast<float>(sign * d[l][1]) : 0.0f;
        rh.ray.dir_z[l] = on ? static_cast<float>(sign * d[l][2]) : 1.0f;
        rh.ray.tnear[l] = 0.0f;
        rh.ray.tfar[l] = tfar;
        rh.ray.mask[l] = 0xFFFFFFFFu;
        rh.ray.flags[l] = 0;
        rh.ray.time[l] = 0.0f;
        rh.hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.primID[l] = RTC_INVALID_GEOMETRY_ID;
      }
      rtcIntersect8(valid, scene, &context, &rh);
      for (int l = 0; l < kPacket; ++l) {
        if (valid[l] == 0 || rh.hit.geomID[l] == RTC_INVALID_GEOMETRY_ID) continue;
        const int tri = static_cast<int>(rh.hit.primID[l]);
        double t = rh.ray.tfar[l], u = rh.hit.u[l], v = rh.hit.v[l];
        intersect_exact(o[l], sign * d[l], vertices_.row(triangles_(tri, 0)).transpose(),
                        vertices_.row(triangles_(tri, 1)).transpose(),
                        vertices_.row(triangles_(tri, 2)).transpose(), t, u, v);
        if (std::abs(t) < best_t[l]) {
          best_t[l] = std::abs(t);
          best[l] = tri;
          bu[l] = u;
          bv[l] = v;
        }
      }
    }
    for (int l = 0; l < kPacket; ++l) {
      const Eigen::Index i = index[l];
      if (i < 0) continue;
      fill(hits, i, best[l], Eigen::Vector3d(1.0 - bu[l] - bv[l], bu[l], bv[l]), best_t[l]);
      if (best[l] >= 0) {
        // Embree traces in float; the point from the weights lies exactly on the triangle, so
        // measure the distance from it.
        hits.distance[i] = (hits.points.row(i) - origins.row(i)).norm();
      }
    }
  }
  return hits;
}

SurfaceHits TriangleBvh::closest_points(const PointsRef& queries, double max_distance) const {
  return closest_points(queries, max_distance, Eigen::VectorXd());
}

SurfaceHits TriangleBvh::closest_points(const PointsRef& queries, double max_distance,
                                        const Eigen::VectorXd& radius_hints) const {
  const std::string where = "TriangleBvh::closest_points";
  detail::require_coordinates(queries, where, "queries");
  if (!(max_distance > 0.0)) throw InvalidInput(where + ": max_distance must be positive");
  const Eigen::Index n = queries.rows();
  if (radius_hints.size() != 0 && radius_hints.size() != n) {
    throw InvalidInput(where + ": one radius hint per query, or none");
  }
  SurfaceHits hits = allocate(n);
  const detail::ClosestPointBvh& bvh = *point_bvh().points;
  const std::vector<Eigen::Index> order = spatial_order(queries);
  const double max_d2 = std::isfinite(max_distance) ? max_distance * max_distance
                                                    : std::numeric_limits<double>::infinity();
  // First every search, in the spatial order, then every fill in that order. A fill reads the
  // scan's own corners and normals, memory the search did not touch; asking for those of the
  // fills a few places ahead lets these reads overlap instead of stalling each fill in turn. The
  // search leaves its triangle, squared distance and weights in the row it fills.
#pragma omp parallel
  {
#pragma omp for schedule(dynamic, 256)
    for (Eigen::Index k = 0; k < n; ++k) {
      const Eigen::Index i = order[static_cast<size_t>(k)];
      double r2 = max_d2;
      if (radius_hints.size() != 0 && std::isfinite(radius_hints[i]) && radius_hints[i] >= 0.0) {
        const double r = radius_hints[i] * (1.0 + 1e-9) + 1e-12;
        r2 = std::min(r2, r * r);
      }
      // closest sets the triangle (-1: none) and, for a hit, the weights.
      Eigen::Vector3d w = Eigen::Vector3d::Zero();
      hits.distance[i] = bvh.closest(queries.row(i).transpose(), r2, hits.triangle[i], w);
      hits.barycentric.row(i) = w.transpose();
    }
#pragma omp for schedule(static)
    for (Eigen::Index k = 0; k < n; ++k) {
      constexpr Eigen::Index kAhead = 8;
      if (k + 2 * kAhead < n) {
        const int t = hits.triangle[order[static_cast<size_t>(k + 2 * kAhead)]];
        if (t >= 0) prefetch(&triangles_(t, 0));
      }
      if (k + kAhead < n) {
        const int t = hits.triangle[order[static_cast<size_t>(k + kAhead)]];
        if (t >= 0) {
          for (int c = 0; c < 3; ++c) {
            prefetch(&vertices_(triangles_(t, c), 0));
            prefetch(&normals_(triangles_(t, c), 0));
          }
        }
      }
      const Eigen::Index i = order[static_cast<size_t>(k)];
      const Eigen::Vector3d w = hits.barycentric.row(i).transpose();
      fill(hits, i, hits.triangle[i], w, std::sqrt(hits.distance[i]));
    }
  }
  return hits;
}

int closest_point_lanes() { return detail::ClosestPointBvh::lanes(); }

}  // namespace mimic
