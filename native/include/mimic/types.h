#pragma once
/// @file types.h
/// The array types of the core, fixed in one place. They are row-major so that a C-contiguous
/// numpy array maps onto them without a copy. Passing anything else will result in an implicit
/// copy at the binding.

#include <Eigen/Core>
#include <iomanip>
#include <sstream>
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

/// The largest coordinate magnitude the core accepts. Embree traces in single precision and the
/// searches square distances, so far larger finite values overflow there (Embree then aborts the
/// process); no face scan in any unit comes near it.
constexpr double kMaxCoordinate = 1e9;

/// Throws InvalidInput unless every entry of `a` is finite and no larger in magnitude than
/// kMaxCoordinate; the message names the row and suggests the unit.
template <typename Derived>
void require_coordinates(const Eigen::DenseBase<Derived>& a, const std::string& where,
                         const std::string& what);

/// Throws InvalidInput unless every index of `triangles` lies in [0, num_vertices); the message
/// names the first triangle that does not.
void require_triangle_indices(
    const Eigen::Ref<const Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>>& triangles,
    Eigen::Index num_vertices, const std::string& where, const std::string& what = "triangles");

/// The most vertices a mesh of the core may have: far beyond any scan, and a count above it is a
/// mistake that would only fill the memory with empty rings.
constexpr long long kMaxVertices = 1LL << 27;

/// Throws InvalidInput unless 0 < `num_vertices` <= kMaxVertices.
void require_vertex_count(long long num_vertices, const std::string& where);

/// The most iterations (or passes, rounds, rings) a cheap loop of the core runs, and the most a
/// solver that rebuilds and factorises a system at each step runs: a count above them is a
/// mistake, not a request, and would keep the process busy for days.
constexpr long long kMaxIterations = 10000;
constexpr long long kMaxSolverIterations = 1000;

/// Throws InvalidInput unless at_least <= `count` <= at_most.
void require_iterations(long long count, const std::string& where, const std::string& what,
                        long long at_least = 0, long long at_most = kMaxIterations);

/// Throws InvalidInput(`where`: `what` has `got` entries, needs `want`) unless they are equal.
void require_size(Eigen::Index got, Eigen::Index want, const std::string& where,
                  const std::string& what);

/// Throws InvalidInput(`where`: `what` have m and n vertices; they must share one mesh) unless
/// `a` and `b` have as many rows.
void require_same_rows(const Eigen::Ref<const Points>& a, const Eigen::Ref<const Points>& b,
                       const std::string& where, const std::string& what);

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

template <typename Derived>
void require_coordinates(const Eigen::DenseBase<Derived>& a, const std::string& where,
                         const std::string& what) {
  require_finite(a, where, what);
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    for (Eigen::Index j = 0; j < a.cols(); ++j) {
      const double x = static_cast<double>(a.derived()(i, j));
      if (x > kMaxCoordinate || x < -kMaxCoordinate) {
        std::ostringstream value;
        value << std::setprecision(3) << x;
        throw InvalidInput(where + ": " + what + " row " + std::to_string(i) +
                           " has a coordinate of " + value.str() +
                           ", beyond the +-1e9 the core handles (a wrong unit, or a stray point)");
      }
    }
  }
}

inline void require_triangle_indices(
    const Eigen::Ref<const Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>>& triangles,
    Eigen::Index num_vertices, const std::string& where, const std::string& what) {
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = triangles(f, k);
      if (v < 0 || v >= num_vertices) {
        throw InvalidInput(where + ": " + what + " row " + std::to_string(f) +
                           " refers to vertex " + std::to_string(v) + ", outside [0, " +
                           std::to_string(num_vertices) + ")");
      }
    }
  }
}

inline void require_vertex_count(long long num_vertices, const std::string& where) {
  if (num_vertices <= 0) throw InvalidInput(where + ": the mesh has no vertices");
  if (num_vertices > kMaxVertices) {
    throw InvalidInput(where + ": num_vertices is " + std::to_string(num_vertices) +
                       ", more than the " + std::to_string(kMaxVertices) + " the core handles");
  }
}

inline void require_iterations(long long count, const std::string& where, const std::string& what,
                               long long at_least, long long at_most) {
  if (count < at_least || count > at_most) {
    throw InvalidInput(where + ": " + what + " is " + std::to_string(count) + ", should lie in [" +
                       std::to_string(at_least) + ", " + std::to_string(at_most) + "]");
  }
}

inline void require_one_per_vertex(const Mask& flags, Eigen::Index n, const std::string& where,
                                   const std::string& what) {
  if (flags.size() != n) {
    throw InvalidInput(where + ": the " + what + " has " + std::to_string(flags.size()) +
                       " entries for " + std::to_string(n) + " vertices");
  }
}

inline void require_same_rows(const Eigen::Ref<const Points>& a, const Eigen::Ref<const Points>& b,
                              const std::string& where, const std::string& what) {
  if (a.rows() != b.rows()) {
    throw InvalidInput(where + ": " + what + " have " + std::to_string(a.rows()) + " and " +
                       std::to_string(b.rows()) + " vertices; they must share one mesh");
  }
}

inline void require_size(Eigen::Index got, Eigen::Index want, const std::string& where,
                         const std::string& what) {
  if (got != want) {
    throw InvalidInput(where + ": " + what + " has " + std::to_string(got) + " entries, needs " +
                       std::to_string(want));
  }
}

}  // namespace mimic::detail
