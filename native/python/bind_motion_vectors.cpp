#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "mimic/motion_vectors.h"

namespace py = pybind11;

namespace mimic::python {

void bind_motion_vectors(py::module_& m) {
  m.def("align_on_region", &align_on_region, py::arg("moving"), py::arg("fixed"), py::arg("region"),
        py::arg("allow_scale") = false,
        "Rigid (or similarity) transform of `moving` onto `fixed` over the region's vertices.");
  py::class_<MotionVectors>(m, "MotionVectors")
      .def_readonly("vectors", &MotionVectors::vectors)
      .def_readonly("stabilisation", &MotionVectors::stabilisation);
  m.def("motion_vectors", &motion_vectors, py::arg("neutral"), py::arg("expression"),
        py::arg("region"), py::arg("stabilise") = true, py::call_guard<py::gil_scoped_release>());
}

}  // namespace mimic::python
