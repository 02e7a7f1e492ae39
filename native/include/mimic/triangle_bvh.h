#pragma once
/// @file triangle_bvh.h
/// Ray casting and closest-point queries against one triangle mesh (a scan), built once and
/// queried from many threads: an Embree 3 scene for rays, and a BVH of our own (a linear BVH
/// over a Morton order, see closest_point_bvh.h) for closest points, each made on first use. Exact
/// ray–triangle hits; exact closest points over triangles, not only vertices.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <memory>
#include <vector>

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

/// Triangles that a closest-point search measures at once on this machine: 8 where the
/// processor has AVX2, else 4. Setting the environment variable MIMIC_NO_AVX2 (to anything)
/// keeps them at 4; the results are the same either way.
int closest_point_lanes();

}  // namespace mimic
