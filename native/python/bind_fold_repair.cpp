#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "mimic/fold_repair.h"

namespace py = pybind11;

namespace mimic::python {

void bind_fold_repair(py::module_& m) {
  m.def("count_flipped_triangles", &count_flipped_triangles, py::arg("reference"),
        py::arg("deformed"), py::arg("triangles"));
  py::class_<UnfoldResult>(m, "UnfoldResult")
      .def_readonly("vertices", &UnfoldResult::vertices)
      .def_readonly("moved", &UnfoldResult::moved)
      .def_readonly("folded_before", &UnfoldResult::folded_before)
      .def_readonly("folded_after", &UnfoldResult::folded_after);
  m.def("unfold", &unfold, py::arg("vertices"), py::arg("reference"), py::arg("topology"),
        py::arg("max_rounds") = 4, py::arg("keep_motion") = false,
        py::call_guard<py::gil_scoped_release>());
  m.def("keep_unfolded_at_folds", &keep_unfolded_at_folds, py::arg("before"), py::arg("after"),
        py::arg("reference"), py::arg("topology"), py::arg("rings") = 2, py::arg("rounds") = 4,
        py::call_guard<py::gil_scoped_release>());
}

}  // namespace mimic::python
