#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include <limits>

#include "bindings.h"
#include "mimic/projection.h"

namespace py = pybind11;

namespace mimic::python {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

void bind_projection(py::module_& m) {
  m.def("cylindrical_projection", &cylindrical_projection, py::arg("scan"), py::arg("vertices"),
        py::arg("axis_point"), py::arg("axis_direction"), py::arg("max_distance") = kInf,
        py::call_guard<py::gil_scoped_release>());
  m.def("normal_projection", &normal_projection, py::arg("scan"), py::arg("vertices"),
        py::arg("normals"), py::arg("max_distance") = kInf,
        py::call_guard<py::gil_scoped_release>());
}

}  // namespace mimic::python
