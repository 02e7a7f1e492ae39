// NumPy 2 support for Debian 12's pybind11 (2.10), which predates it.
//
// pybind11 reads NumPy's C-API table by slot number. NumPy 2 moved PyArray_CopyInto from slot
// 82 to slot 50 and left 82 empty; pybind11 2.10 copies every Eigen argument taken by value
// (masks, weights, options' vectors) through that slot, so under NumPy 2 the call jumps to
// address zero. This fills the slot pybind11 uses from the table NumPy really has, once, at
// import. Nothing else that this module uses reads a table slot or a descriptor field that
// NumPy 2 moved: arrays are made with explicit strides and checked through PyArray_EquivTypes.
#include <pybind11/numpy.h>

#include <string>

#include "bindings.h"

namespace py = pybind11;

namespace mimic::python {

namespace {

constexpr int kNumpy2CopyIntoSlot = 50;

int numpy_major_version() {
  const std::string version = py::str(py::module_::import("numpy").attr("__version__"));
  return std::stoi(version.substr(0, version.find('.')));
}

}  // namespace

void adapt_to_numpy() {
  auto& api = py::detail::npy_api::get();
  if (numpy_major_version() < 2) return;
  py::object capsule = py::module_::import("numpy._core._multiarray_umath").attr("_ARRAY_API");
  auto** table = static_cast<void**>(PyCapsule_GetPointer(capsule.ptr(), nullptr));
  if (table == nullptr) throw py::error_already_set();
  using CopyInto = decltype(api.PyArray_CopyInto_);
  api.PyArray_CopyInto_ = reinterpret_cast<CopyInto>(table[kNumpy2CopyIntoSlot]);
}

}  // namespace mimic::python
