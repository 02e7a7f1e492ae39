#pragma once
/// @file triangle_bvh.h
/// Ray casting and closest-point queries against one triangle mesh (a scan), built once and
/// queried from many threads: an Embree 3 scene for rays, and a BVH of our own (a linear BVH
/// over a Morton order) for closest points, each made on first use. Exact ray–triangle hits;
/// exact closest points over triangles, not only vertices.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <limits>
#include <memory>
#include <vector>

#include "mimic/mesh_topology.h"
#include "mimic/types.h"

namespace mimic {

/// Where queries met the surface. Rows with triangle == -1 found nothing; their other fields
/// are NaN.
struct SurfaceHits {
  Points points;             ///< #Q by 3 positions on the surface
  Eigen::VectorXi triangle;  ///< #Q triangle index, or -1
  Points barycentric;        ///< #Q by 3 weights of the triangle's corners
  Eigen::VectorXd distance;  ///< #Q distance from the query (|t| for rays)
  Points normals;            ///< #Q by 3 interpolated unit vertex normals
  Eigen::Matrix<bool, Eigen::Dynamic, 1> on_boundary;  ///< the point lies on a boundary edge

  /// n rows that found nothing.
  static SurfaceHits none(Eigen::Index n);
  /// Row `to` becomes row `from` of `other`.
  void set_row(Eigen::Index to, const SurfaceHits& other, Eigen::Index from);
};

class TriangleBvh {
 public:
  /// Takes the mesh and finds its boundary and vertex normals; the search structures are built
  /// on first use, or by prepare().
  /// @param[in] vertices   #V by 3
  /// @param[in] triangles  #F by 3
  /// @pre #F ≥ 1, finite vertices, valid indices
  TriangleBvh(const PointsRef& vertices, const TrianglesRef& triangles);
  ~TriangleBvh();
  TriangleBvh(const TriangleBvh&) = delete;
  TriangleBvh& operator=(const TriangleBvh&) = delete;

  /// The hit of each ray nearest to its origin within max_distance. With both_directions, the
  /// ray is also traced backwards and the nearer of the two hits wins (distance is |t|).
  /// @param[in] origins     #Q by 3
  /// @param[in] directions  #Q by 3, any non-zero length
  SurfaceHits ray_cast(const PointsRef& origins, const PointsRef& directions,
                       bool both_directions = false,
                       double max_distance = std::numeric_limits<double>::infinity()) const;

  /// The closest surface point of each query within max_distance (over triangles).
  /// @param[in] queries #Q by 3
  SurfaceHits closest_points(const PointsRef& queries,
                             double max_distance = std::numeric_limits<double>::infinity()) const;

  /// The same, with a search radius per query (an upper bound on its distance, such as the
  /// distance to a surface point found before: a tight one makes the search much cheaper).
  /// Radii above max_distance are cut to it; NaN or infinite ones mean max_distance.
  SurfaceHits closest_points(const PointsRef& queries, double max_distance,
                             const Eigen::VectorXd& radius_hints) const;

  /// Builds the search structures now instead of on first use (to time them, or to keep the
  /// first query fast): the closest-point BVH and, with rays, the ray-casting scene.
  void prepare(bool closest_points = true, bool rays = false) const;

  const Points& vertices() const { return vertices_; }
  const Triangles& triangles() const { return triangles_; }
  /// #V flags: the vertex lies on the boundary of the surface (holes, cut edges).
  const std::vector<bool>& boundary_vertices() const { return boundary_vertex_; }
  /// #V by 3 area-weighted unit vertex normals of the surface.
  const Points& vertex_normals() const { return normals_; }

 private:
  struct Scene;
  Points vertices_;
  Triangles triangles_;
  std::vector<unsigned char> boundary_edge_bits_;
  std::vector<bool> boundary_vertex_;
  Points normals_;
  std::unique_ptr<Scene> scene_;

  const Scene& ray_scene() const;
  const Scene& point_bvh() const;

  void fill(SurfaceHits& hits, Eigen::Index q, int triangle, const Eigen::Vector3d& weights,
            double distance) const;
};

/// The point of the segments ab, bc and ca nearest to p, as barycentric weights (wa, wb, wc) of
/// the triangle they bound: what a triangle with no area (a corner repeated, or its corners on
/// a line) is.
inline Eigen::Vector3d closest_point_on_edges(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                              const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d* corner[3] = {&a, &b, &c};
  Eigen::Vector3d best(1.0, 0.0, 0.0);
  double best_d2 = (p - a).squaredNorm();
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d& x = *corner[k];
    const Eigen::Vector3d e = *corner[(k + 1) % 3] - x;
    const double ee = e.squaredNorm();
    const double t = ee > 0.0 ? std::clamp((p - x).dot(e) / ee, 0.0, 1.0) : 0.0;
    const double d2 = (x + t * e - p).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best.setZero();
      best[k] = 1.0 - t;
      best[(k + 1) % 3] = t;
    }
  }
  return best;
}

/// Triangles that a closest-point search measures at once on this machine: 8 where the
/// processor has AVX2, else 4. Setting the environment variable MIMIC_NO_AVX2 (to anything)
/// keeps them at 4; the results are the same either way.
int closest_point_lanes();

/// The point of triangle (a, b, c) closest to p, as barycentric weights (wa, wb, wc). A weight
/// is exactly zero when the point lies on the opposite edge or at a corner. A triangle with no
/// area is its edges. Inline: it is the inner loop of every closest-point query.
inline Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                                 const Eigen::Vector3d& b,
                                                 const Eigen::Vector3d& c) {
  // Voronoi regions of the triangle's features, tested in turn (Ericson, Real-Time Collision
  // Detection, 5.1.5). Its divisions are by squared edge lengths and the squared area, all
  // positive once the normal is not zero.
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  if (!(ab.cross(ac).squaredNorm() > 0.0)) return closest_point_on_edges(p, a, b, c);
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return {1.0, 0.0, 0.0};
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return {0.0, 1.0, 0.0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    const double v = d1 / (d1 - d3);
    return {1.0 - v, v, 0.0};
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return {0.0, 0.0, 1.0};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    const double w = d2 / (d2 - d6);
    return {1.0 - w, 0.0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0.0, 1.0 - w, w};
  }
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0.0)) return {1.0, 0.0, 0.0};  // degenerate triangle
  const double v = vb / denom, w = vc / denom;
  return {1.0 - v - w, v, w};
}

}  // namespace mimic
