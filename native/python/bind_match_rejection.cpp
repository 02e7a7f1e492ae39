#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include <limits>

#include "bindings.h"
#include "mimic/match_rejection.h"

namespace py = pybind11;

namespace mimic::python {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

void bind_match_rejection(py::module_& m) {
  OptionsClass<RejectionOptions>(m, "RejectionOptions",
                                 "Which matches of a vertex on a scan to refuse.")
      .field("max_distance", &RejectionOptions::max_distance, "farther matches are rejected")
      .field("max_normal_angle_deg", &RejectionOptions::max_normal_angle_deg,
             "larger angles between the normals are rejected")
      .field("reject_boundary", &RejectionOptions::reject_boundary,
             "reject matches on the scan's boundary")
      .done();
  py::class_<MatchRejection>(m, "MatchRejection")
      .def_readonly("accepted", &MatchRejection::accepted)
      .def_readonly("missing", &MatchRejection::missing)
      .def_readonly("too_far", &MatchRejection::too_far)
      .def_readonly("normals_disagree", &MatchRejection::normals_disagree)
      .def_readonly("on_boundary", &MatchRejection::on_boundary);
  m.def("scan_orientation", &scan_orientation, py::arg("hits"), py::arg("vertex_normals"),
        py::arg("max_distance"));
  m.def("reject_matches", &reject_matches, py::arg("hits"), py::arg("vertex_normals"),
        py::arg("orientation"), py::arg("options"), py::arg("candidates") = Mask());
}

}  // namespace mimic::python
