#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "mimic/smoothing.h"

namespace py = pybind11;

namespace mimic::python {

void bind_smoothing(py::module_& m) {
  m.def("laplacian_smooth", &laplacian_smooth, py::arg("vertices"), py::arg("topology"),
        py::arg("factor"), py::arg("iterations"), py::arg("mask") = Mask(),
        py::call_guard<py::gil_scoped_release>());
  m.def("taubin_smooth", &taubin_smooth, py::arg("vertices"), py::arg("topology"), py::arg("lam"),
        py::arg("mu"), py::arg("iterations"), py::arg("mask") = Mask(),
        py::call_guard<py::gil_scoped_release>());
  m.def("border_ring", &border_ring, py::arg("topology"), py::arg("region"), py::arg("width") = 1);
  m.def("border_smooth", &border_smooth, py::arg("vertices"), py::arg("topology"),
        py::arg("region"), py::arg("passes") = 2, py::arg("width") = 1,
        py::call_guard<py::gil_scoped_release>());
}

}  // namespace mimic::python
