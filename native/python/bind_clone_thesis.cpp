#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "mimic/clone_thesis.h"

namespace py = pybind11;

namespace mimic::python {

void bind_clone_thesis(py::module_& m) {
  m.def("clone_thesis", &clone_thesis, py::arg("target_neutral"), py::arg("motion"),
        py::arg("source"), py::arg("topology"), py::arg("intensity") = 1.0,
        py::arg("smoothing") = 0.5, py::call_guard<py::gil_scoped_release>());
}

}  // namespace mimic::python
