#pragma once
/// @file kdtree.h
/// A k-d tree over 3-D points (nanoflann), built once and queried many times.
/// Thesis 3.1.3 uses one for the dense nearest-point search.

#include <Eigen/Core>
#include <memory>
#include <utility>
#include <vector>

#include "mimic/types.h"

namespace mimic {

class KdTree {
 public:
  /// @param[in] points     #P by 3 points, copied and owned by the tree
  /// @param[in] leaf_size  points per leaf; 10 to 20 is fast for queries
  /// @pre #P ≥ 1, all finite
  explicit KdTree(const PointsRef& points, int leaf_size = 12);
  ~KdTree();
  KdTree(const KdTree&) = delete;
  KdTree& operator=(const KdTree&) = delete;
  KdTree(KdTree&&) noexcept;
  KdTree& operator=(KdTree&&) noexcept;

  Eigen::Index size() const { return points_.rows(); }
  const Points& points() const { return points_; }

  /// Nearest tree point of each query, in parallel.
  /// @param[in]  queries    #Q by 3
  /// @param[out] indices    #Q indices into points()
  /// @param[out] distances  #Q Euclidean (not squared) distances
  void nearest(const PointsRef& queries, Eigen::VectorXi& indices,
               Eigen::VectorXd& distances) const;

  /// The k nearest tree points of each query, nearest first, in parallel.
  /// @param[out] indices    #Q by k
  /// @param[out] distances  #Q by k Euclidean distances
  /// @pre 1 ≤ k ≤ size()
  void knn(const PointsRef& queries, int k, Eigen::MatrixXi& indices,
           Eigen::MatrixXd& distances) const;

  /// Every tree point within `radius` of `query`, nearest first, as (index, distance).
  std::vector<std::pair<int, double>> radius(const Eigen::Vector3d& query, double radius) const;

 private:
  struct Index;
  Points points_;  // declared before the index, which refers to it
  std::unique_ptr<Index> index_;
};

}  // namespace mimic
