#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "mimic/expression_transfer.h"

namespace py = pybind11;

namespace mimic::python {

void bind_expression(py::module_& m) {
  m.def("align_on_region", &align_on_region, py::arg("moving"), py::arg("fixed"), py::arg("region"),
        py::arg("allow_scale") = false,
        "Rigid (or similarity) transform of `moving` onto `fixed` over the region's vertices.");
  py::class_<MotionVectors>(m, "MotionVectors")
      .def_readonly("vectors", &MotionVectors::vectors)
      .def_readonly("stabilisation", &MotionVectors::stabilisation);
  m.def("motion_vectors", &motion_vectors, py::arg("neutral"), py::arg("expression"),
        py::arg("region"), py::arg("stabilise") = true, py::call_guard<py::gil_scoped_release>());
  m.def("clone_thesis", &clone_thesis, py::arg("target_neutral"), py::arg("motion"),
        py::arg("source"), py::arg("topology"), py::arg("intensity") = 1.0,
        py::arg("smoothing") = 0.5, py::call_guard<py::gil_scoped_release>());
  py::class_<DeformationTransfer>(m, "DeformationTransfer",
                                  "Deformation transfer onto one target, factorised once.")
      .def(py::init<const PointsRef&, const TrianglesRef&, const Mask&, double, double>(),
           py::arg("target_neutral"), py::arg("triangles"), py::arg("anchors"),
           py::arg("anchor_weight") = 1.0, py::arg("motion_weight") = 0.0,
           py::call_guard<py::gil_scoped_release>())
      .def("transfer", &DeformationTransfer::transfer, py::arg("source_neutral"),
           py::arg("source_expression"), py::arg("intensity") = 1.0,
           py::call_guard<py::gil_scoped_release>())
      .def_property_readonly("target", &DeformationTransfer::target);
}

}  // namespace mimic::python
