#pragma once
/// @file types.h
/// The array types of the core, fixed in one place. They are row-major so that a C-contiguous
/// numpy array maps onto them without a copy. Passing anything else will result in an implicit
/// copy at the binding.

#include <Eigen/Core>
#include <string>

namespace mimic {

/// #P by 3 points, one per row.
using Points = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// #F by 3 vertex indices of triangles, one per row.
using Triangles = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// #F by k vertex indices of faces with k corners each (used where non-triangles must be refused).
using Faces = Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
/// #P by k row-major scalars: per-vertex attributes such as weights or masks.
using Attributes = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// #V flags, one per vertex (a region, the matched vertices, ...).
using Mask = Eigen::Matrix<bool, Eigen::Dynamic, 1>;

using PointsRef = Eigen::Ref<const Points>;
using TrianglesRef = Eigen::Ref<const Triangles>;

namespace detail {

/// Throws InvalidInput(`where`: `what` contains NaN or infinity) when any entry is not finite.
template <typename Derived>
void require_finite(const Eigen::DenseBase<Derived>& a, const std::string& where,
                    const std::string& what);

/// Throws InvalidInput(`where`: the `what` has k entries for n vertices) unless `flags` has one
/// entry per vertex of a mesh of n.
void require_one_per_vertex(const Mask& flags, Eigen::Index n, const std::string& where,
                            const std::string& what);

}  // namespace detail
}  // namespace mimic

#include "mimic/errors.h"

namespace mimic::detail {

template <typename Derived>
void require_finite(const Eigen::DenseBase<Derived>& a, const std::string& where,
                    const std::string& what) {
  if (!a.derived().allFinite()) {
    throw InvalidInput(where + ": " + what + " contains NaN or infinity");
  }
}

inline void require_one_per_vertex(const Mask& flags, Eigen::Index n, const std::string& where,
                                   const std::string& what) {
  if (flags.size() != n) {
    throw InvalidInput(where + ": the " + what + " has " + std::to_string(flags.size()) +
                       " entries for " + std::to_string(n) + " vertices");
  }
}

}  // namespace mimic::detail
