#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "mimic/bounded_least_squares.h"

namespace py = pybind11;

namespace mimic::python {

void bind_bounded_least_squares(py::module_& m) {
  m.def("bounded_least_squares", &bounded_least_squares, py::arg("h"), py::arg("g"),
        py::arg("lower"), py::arg("upper"));
}

}  // namespace mimic::python
