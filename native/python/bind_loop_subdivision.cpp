#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "mimic/loop_subdivision.h"

namespace py = pybind11;

namespace mimic::python {

void bind_loop_subdivision(py::module_& m) {
  py::class_<LoopSubdivision>(m, "LoopSubdivision",
                              "Loop subdivision of one triangle topology; stencils built once.")
      .def(py::init<Eigen::Index, const Eigen::Ref<const Faces>&, int>(), py::arg("num_vertices"),
           py::arg("faces"), py::arg("level"), py::call_guard<py::gil_scoped_release>())
      .def_property_readonly("level", &LoopSubdivision::level)
      .def_property_readonly("num_control_vertices", &LoopSubdivision::num_control_vertices)
      .def_property_readonly("num_refined_vertices", &LoopSubdivision::num_refined_vertices)
      .def_property_readonly("refined_faces", &LoopSubdivision::refined_faces)
      .def("refine", &LoopSubdivision::refine, py::arg("vertices"),
           py::call_guard<py::gil_scoped_release>(), "(V,3) -> (R,3) Loop-refined positions")
      .def("refine_linear", &LoopSubdivision::refine_linear, py::arg("values"),
           py::call_guard<py::gil_scoped_release>(),
           "(V,k) -> (R,k) linearly refined per-vertex values (masks, weights)");
}

}  // namespace mimic::python
