#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "mimic/snap_to_surface.h"

namespace py = pybind11;

namespace mimic::python {

void bind_snap_to_surface(py::module_& m) {
  py::class_<SnapResult>(m, "SnapResult")
      .def_readonly("vertices", &SnapResult::vertices)
      .def_readonly("matched", &SnapResult::matched)
      .def_readonly("rejection", &SnapResult::rejection);
  m.def("snap_to_surface", &snap_to_surface, py::arg("vertices"), py::arg("topology"),
        py::arg("scan"), py::arg("orientation"), py::arg("rejection"),
        py::arg("candidates") = Mask(), py::arg("diffusion_passes") = 30,
        py::call_guard<py::gil_scoped_release>());
}

}  // namespace mimic::python
