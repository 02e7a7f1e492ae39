#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "mimic/deformation_transfer.h"

namespace py = pybind11;

namespace mimic::python {

void bind_deformation_transfer(py::module_& m) {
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
