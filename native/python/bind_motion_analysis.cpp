#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings.h"
#include "mimic/motion_analysis.h"

namespace py = pybind11;

namespace mimic::python {

void bind_motion_analysis(py::module_& m) {
  py::class_<MotionAnalysisOptions>(m, "MotionAnalysisOptions")
      .def(py::init([](double min_motion_mm, double quadrant_overlap_deg) {
             MotionAnalysisOptions o{min_motion_mm, quadrant_overlap_deg};
             o.check("MotionAnalysisOptions");
             return o;
           }),
           py::arg("min_motion_mm") = MotionAnalysisOptions{}.min_motion_mm,
           py::arg("quadrant_overlap_deg") = MotionAnalysisOptions{}.quadrant_overlap_deg)
      .def_readonly("min_motion_mm", &MotionAnalysisOptions::min_motion_mm)
      .def_readonly("quadrant_overlap_deg", &MotionAnalysisOptions::quadrant_overlap_deg);
  py::class_<PlaneMotion>(m, "PlaneMotion")
      .def_readonly("horizontal", &PlaneMotion::horizontal)
      .def_readonly("vertical", &PlaneMotion::vertical)
      .def_readonly("length_absolute", &PlaneMotion::length_absolute)
      .def_readonly("length_vertical", &PlaneMotion::length_vertical)
      .def_readonly("length_horizontal", &PlaneMotion::length_horizontal)
      .def_readonly("orientation_deg", &PlaneMotion::orientation_deg)
      .def_readonly("quadrant", &PlaneMotion::quadrant)
      .def_readonly("quadrant_bits", &PlaneMotion::quadrant_bits);
  py::class_<MotionAnalysis>(m, "MotionAnalysis")
      .def_readonly("front", &MotionAnalysis::front)
      .def_readonly("side", &MotionAnalysis::side)
      .def_readonly("length_3d", &MotionAnalysis::length_3d)
      .def_readonly("options", &MotionAnalysis::options);
  m.def("analyse_motion", &analyse_motion, py::arg("motion"),
        py::arg("options") = MotionAnalysisOptions{}, py::call_guard<py::gil_scoped_release>(),
        "Per-vertex orientation, lengths and quadrants of (V,3) motion in the template's axes.");
  py::class_<LengthStatistics>(m, "LengthStatistics")
      .def_readonly("mean", &LengthStatistics::mean)
      .def_readonly("median", &LengthStatistics::median)
      .def_readonly("p95", &LengthStatistics::p95);
  py::class_<PlaneStatistics>(m, "PlaneStatistics")
      .def_readonly("quadrants", &PlaneStatistics::quadrants)
      .def_readonly("orientation_histogram", &PlaneStatistics::orientation_histogram)
      .def_readonly("absolute", &PlaneStatistics::absolute)
      .def_readonly("vertical", &PlaneStatistics::vertical)
      .def_readonly("horizontal", &PlaneStatistics::horizontal);
  py::class_<RegionStatistics>(m, "RegionStatistics")
      .def_readonly("vertices", &RegionStatistics::vertices)
      .def_readonly("front", &RegionStatistics::front)
      .def_readonly("side", &RegionStatistics::side)
      .def_readonly("motion_3d", &RegionStatistics::motion_3d);
  m.def("region_statistics", &region_statistics, py::arg("analysis"), py::arg("region"),
        py::call_guard<py::gil_scoped_release>());
  m.def("motion_symmetry", &motion_symmetry, py::arg("motion"), py::arg("mirror"), py::arg("left"),
        py::call_guard<py::gil_scoped_release>());
}

}  // namespace mimic::python
