#include "mimic/kdtree.h"

#include <cmath>
#include <nanoflann.hpp>
#include <string>

#include "mimic/errors.h"

namespace mimic {

namespace {

struct PointsAdaptor {
  const Points* points;
  size_t kdtree_get_point_count() const { return static_cast<size_t>(points->rows()); }
  double kdtree_get_pt(size_t i, size_t d) const {
    return (*points)(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(d));
  }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};

using Tree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PointsAdaptor>,
                                        PointsAdaptor, 3, int>;

}  // namespace

struct KdTree::Index {
  PointsAdaptor adaptor;
  Tree tree;
  Index(const Points* p, int leaf)
      : adaptor{p}, tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(leaf)) {}
};

KdTree::KdTree(const PointsRef& points, int leaf_size) : points_(points) {
  const std::string where = "KdTree";
  if (points_.rows() == 0) throw InvalidInput(where + ": no points to index");
  if (leaf_size < 1) throw InvalidInput(where + ": leaf_size must be at least 1");
  detail::require_coordinates(points_, where, "points");
  index_ = std::make_unique<Index>(&points_, leaf_size);
}

KdTree::~KdTree() = default;
KdTree::KdTree(KdTree&&) noexcept = default;
KdTree& KdTree::operator=(KdTree&&) noexcept = default;

void KdTree::nearest(const PointsRef& queries, Eigen::VectorXi& indices,
                     Eigen::VectorXd& distances) const {
  detail::require_coordinates(queries, "KdTree::nearest", "queries");
  const Eigen::Index n = queries.rows();
  indices.resize(n);
  distances.resize(n);
#pragma omp parallel for schedule(static)
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d q = queries.row(i).transpose();
    int index = 0;
    double d2 = 0.0;
    nanoflann::KNNResultSet<double, int> result(1);
    result.init(&index, &d2);
    index_->tree.findNeighbors(result, q.data(), nanoflann::SearchParams());
    indices[i] = index;
    distances[i] = std::sqrt(d2);
  }
}

void KdTree::knn(const PointsRef& queries, int k, Eigen::MatrixXi& indices,
                 Eigen::MatrixXd& distances) const {
  const std::string where = "KdTree::knn";
  if (k < 1 || k > size()) {
    throw InvalidInput(where + ": k must be in [1, " + std::to_string(size()) + "], got " +
                       std::to_string(k));
  }
  detail::require_coordinates(queries, where, "queries");
  const Eigen::Index n = queries.rows();
  indices.resize(n, k);
  distances.resize(n, k);
#pragma omp parallel
  {
    std::vector<int> idx(static_cast<size_t>(k));
    std::vector<double> d2(static_cast<size_t>(k));
#pragma omp for schedule(static)
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Vector3d q = queries.row(i).transpose();
      nanoflann::KNNResultSet<double, int> result(static_cast<size_t>(k));
      result.init(idx.data(), d2.data());
      index_->tree.findNeighbors(result, q.data(), nanoflann::SearchParams());
      for (int j = 0; j < k; ++j) {
        indices(i, j) = idx[static_cast<size_t>(j)];
        distances(i, j) = std::sqrt(d2[static_cast<size_t>(j)]);
      }
    }
  }
}

std::vector<std::pair<int, double>> KdTree::radius(const Eigen::Vector3d& query,
                                                   double radius) const {
  const std::string where = "KdTree::radius";
  if (!query.allFinite()) throw InvalidInput(where + ": query contains NaN or infinity");
  if (!(radius >= 0.0)) throw InvalidInput(where + ": radius must be non-negative");
  std::vector<std::pair<int, double>> found;
  nanoflann::SearchParams params;
  params.sorted = true;
  index_->tree.radiusSearch(query.data(), radius * radius, found, params);
  for (auto& f : found) f.second = std::sqrt(f.second);
  return found;
}

}  // namespace mimic
