#pragma once
// Vertex-index arrays (triangles, faces, landmark corners) and points as the binding takes them.
//
// pybind11's own Eigen caster converts any numpy array it is given with NumPy's forced cast:
// int64 indices beyond 2^31 wrap silently to small valid-looking ones, and floats are truncated.
// This caster takes the place of the Eigen one for the core's index types: an int32 C-contiguous
// array is mapped without a copy, any other integer array is copied after its values are checked
// to fit, and a float, bool or wrongly shaped array is refused with a ValueError that says what
// it got. Whether each index names a vertex is the core's check, which knows the vertex count.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <climits>
#include <memory>
#include <string>

#include "mimic/errors.h"
#include "mimic/types.h"

namespace mimic::python::detail {

namespace py = pybind11;

/// The array `src` is, or (when converting) can be made into; a null handle otherwise.
inline py::array as_array(py::handle src, bool convert) {
  if (py::isinstance<py::array>(src)) return py::reinterpret_borrow<py::array>(src);
  if (!convert || src.is_none()) return py::array();
  return py::array::ensure(src);
}

/// An array's dtype kind ('i', 'u', 'f', ...) and item size, read through Python: Debian's
/// pybind11 reads them from NumPy 1's descriptor layout, and NumPy 2 moved the item size.
inline char dtype_kind(const py::array& a) {
  return py::str(a.dtype().attr("kind")).cast<std::string>()[0];
}
inline int dtype_itemsize(const py::array& a) { return a.dtype().attr("itemsize").cast<int>(); }

/// An array's shape as Python prints it: "(4, 2)", "(0,)".
inline std::string shape_text(const py::array& a) {
  std::string shape = "(";
  for (py::ssize_t d = 0; d < a.ndim(); ++d) shape += (d ? ", " : "") + std::to_string(a.shape(d));
  return shape + (a.ndim() == 1 ? ",)" : ")");
}

/// What a caster hands the core: a Ref over the caller's own array when it is already of the
/// core's scalar type, two-dimensional and C-contiguous (no copy), else over a converted copy.
template <typename Matrix>
class HeldArray {
 public:
  using Ref = Eigen::Ref<const Matrix>;
  using Scalar = typename Matrix::Scalar;

  /// Holds `a` as a rows by cols matrix; false when NumPy cannot convert it.
  bool hold(const py::array& a, Eigen::Index rows, Eigen::Index cols) {
    if (a.ndim() == 2 && py::isinstance<py::array_t<Scalar>>(a) &&
        (a.flags() & py::array::c_style) != 0) {
      keep_ = a;
      ref_ = std::make_unique<Ref>(
          Eigen::Map<const Matrix>(static_cast<const Scalar*>(a.data()), rows, cols));
      return true;
    }
    auto c = py::array_t<Scalar, py::array::c_style | py::array::forcecast>::ensure(a);
    if (!c) return false;
    copy_ = Eigen::Map<const Matrix>(c.data(), rows, cols);
    ref_ = std::make_unique<Ref>(copy_);
    return true;
  }

  operator Ref*() { return ref_.get(); }
  operator Ref&() { return *ref_; }
  template <typename T>
  using cast_op_type = py::detail::cast_op_type<T>;

 private:
  py::object keep_;
  Matrix copy_;
  std::unique_ptr<Ref> ref_;
};

template <int Cols>
class IndexArrayCaster
    : public HeldArray<Eigen::Matrix<int, Eigen::Dynamic, Cols, Eigen::RowMajor>> {
 public:
  bool load(py::handle src, bool convert) {
    py::array a = as_array(src, convert);
    if (!a) return false;
    const char kind = dtype_kind(a);
    if (kind != 'i' && kind != 'u') {
      throw mimic::InvalidInput("vertex indices should be integers, dtype is " +
                                std::string(py::str(a.dtype())));
    }
    const int columns = Cols == Eigen::Dynamic ? -1 : Cols;
    const bool shape_ok =
        a.ndim() == 2 ? (columns < 0 || a.shape(1) == columns) : (a.ndim() == 1 && a.size() == 0);
    if (!shape_ok) {
      throw mimic::InvalidInput("vertex indices should have shape (F, " +
                                (columns < 0 ? std::string("k") : std::to_string(columns)) +
                                "), shape is " + shape_text(a));
    }
    const int itemsize = dtype_itemsize(a);
    if (a.size() > 0 && !(kind == 'i' && itemsize <= 4) && !(kind == 'u' && itemsize < 4)) {
      const auto low = a.attr("min")().cast<long long>();
      const auto high = a.attr("max")().cast<long long>();
      if (low < INT_MIN || high > INT_MAX) {
        throw mimic::InvalidInput("vertex index " + std::to_string(low < INT_MIN ? low : high) +
                                  " does not fit in 32 bits");
      }
    }
    const Eigen::Index rows = a.ndim() == 2 ? a.shape(0) : 0;
    const Eigen::Index cols = a.ndim() == 2 ? a.shape(1) : (columns < 0 ? 0 : columns);
    return this->hold(a, rows, cols);
  }
};

/// (N,3) float64 points: mapped without a copy when the array is exactly that, else copied
/// from any real-valued array of that shape; anything else is refused with a ValueError that
/// says what was given (pybind11's own caster answers a TypeError listing every signature).
class PointsCaster : public HeldArray<mimic::Points> {
 public:
  bool load(py::handle src, bool convert) {
    py::array a = as_array(src, convert);
    if (!a) return false;
    const char kind = dtype_kind(a);
    if (kind != 'f' && kind != 'i' && kind != 'u') {
      throw mimic::InvalidInput("points should be real numbers, dtype is " +
                                std::string(py::str(a.dtype())));
    }
    const bool empty_vector = a.ndim() == 1 && a.size() == 0;
    if (!(a.ndim() == 2 && a.shape(1) == 3) && !empty_vector) {
      throw mimic::InvalidInput("points should have shape (N, 3), shape is " + shape_text(a));
    }
    return hold(a, empty_vector ? 0 : a.shape(0), 3);
  }
};

}  // namespace mimic::python::detail

namespace pybind11::detail {

template <>
struct type_caster<mimic::PointsRef> : mimic::python::detail::PointsCaster {
  static constexpr auto name = const_name("numpy.ndarray[numpy.float64[m, 3]]");
};

template <>
struct type_caster<mimic::TrianglesRef> : mimic::python::detail::IndexArrayCaster<3> {
  static constexpr auto name = const_name("numpy.ndarray[numpy.int32[m, 3]]");
};

template <>
struct type_caster<Eigen::Ref<const mimic::Faces>>
    : mimic::python::detail::IndexArrayCaster<Eigen::Dynamic> {
  static constexpr auto name = const_name("numpy.ndarray[numpy.int32[m, k]]");
};

}  // namespace pybind11::detail
