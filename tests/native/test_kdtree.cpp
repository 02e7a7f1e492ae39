#include <gtest/gtest.h>

#include "mimic/errors.h"
#include "mimic/kdtree.h"

namespace mimic {
namespace {

Points grid(int n) {
  Points p(n * n * n, 3);
  int k = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int l = 0; l < n; ++l) p.row(k++) << i, j, l;
  return p;
}

TEST(KdTree, NearestOnAGridIsExact) {
  const Points p = grid(5);
  const KdTree tree(p);
  Points q(3, 3);
  q << 1.2, 2.9, 0.1, -3, -3, -3, 4.4, 0.6, 2.5001;
  Eigen::VectorXi idx;
  Eigen::VectorXd dist;
  tree.nearest(q, idx, dist);
  EXPECT_EQ(p.row(idx[0]), Eigen::RowVector3d(1, 3, 0));
  EXPECT_EQ(p.row(idx[1]), Eigen::RowVector3d(0, 0, 0));
  EXPECT_EQ(p.row(idx[2]), Eigen::RowVector3d(4, 1, 3));
  EXPECT_NEAR(dist[1], std::sqrt(27.0), 1e-12);
}

TEST(KdTree, KnnIsSortedAndRadiusFindsTheShell) {
  const Points p = grid(5);
  const KdTree tree(p);
  Eigen::MatrixXi idx;
  Eigen::MatrixXd dist;
  tree.knn(Eigen::RowVector3d(2, 2, 2), 7, idx, dist);
  EXPECT_DOUBLE_EQ(dist(0, 0), 0.0);
  for (int j = 1; j < 7; ++j) EXPECT_DOUBLE_EQ(dist(0, j), 1.0);
  const auto found = tree.radius({2, 2, 2}, 1.0 + 1e-9);
  EXPECT_EQ(found.size(), 7u);
  EXPECT_DOUBLE_EQ(found.front().second, 0.0);
  EXPECT_THROW(tree.knn(Eigen::RowVector3d(0, 0, 0), 0, idx, dist), InvalidInput);
  EXPECT_THROW(tree.knn(Eigen::RowVector3d(0, 0, 0), 126, idx, dist), InvalidInput);
}

TEST(KdTree, RefusesEmptyAndNaN) {
  EXPECT_THROW(KdTree(Points(0, 3)), InvalidInput);
  Points p = grid(2);
  p(3, 1) = std::nan("");
  EXPECT_THROW(KdTree{p}, InvalidInput);
}

}  // namespace
}  // namespace mimic
