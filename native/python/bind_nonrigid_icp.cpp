#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings.h"
#include "mimic/nonrigid_icp.h"

namespace py = pybind11;

namespace mimic::python {

void bind_nonrigid_icp(py::module_& m) {
  OptionsClass<NonrigidIcpOptions>(m, "NonrigidIcpOptions",
                                   "The non-rigid ICP's settings; the defaults are the core's.")
      .field("stiffness", &NonrigidIcpOptions::stiffness, "smoothness weight per stage, decreasing")
      .field("iterations_per_stage", &NonrigidIcpOptions::iterations_per_stage,
             "closest-point iterations of each stage")
      .field("landmark_weight", &NonrigidIcpOptions::landmark_weight,
             "landmark weight per unit of stiffness")
      .field("tension", &NonrigidIcpOptions::tension, "membrane tension beside the bending")
      .field("bending_weights", &NonrigidIcpOptions::bending_weights,
             "per-vertex factors on the bending term, or empty")
      .field("tension_weights", &NonrigidIcpOptions::tension_weights,
             "per-vertex factors on the tension, or empty")
      .field("point_to_plane", &NonrigidIcpOptions::point_to_plane,
             "1 slides freely along the scan, 0 is point-to-point")
      .field("proximity", &NonrigidIcpOptions::proximity,
             "keeps the system definite where nothing else pins it")
      .field("rejection", &NonrigidIcpOptions::rejection, "which matches to refuse")
      .done();

  py::class_<IcpIteration>(m, "IcpIteration")
      .def_readonly("stiffness", &IcpIteration::stiffness)
      .def_readonly("accepted", &IcpIteration::accepted)
      .def_readonly("missing", &IcpIteration::missing)
      .def_readonly("too_far", &IcpIteration::too_far)
      .def_readonly("normals_disagree", &IcpIteration::normals_disagree)
      .def_readonly("on_boundary", &IcpIteration::on_boundary)
      .def_readonly("rms_distance", &IcpIteration::rms_distance)
      .def_readonly("factorised", &IcpIteration::factorised);

  py::class_<NonrigidIcpResult>(m, "NonrigidIcpResult")
      .def_readonly("vertices", &NonrigidIcpResult::vertices)
      .def_readonly("matched", &NonrigidIcpResult::matched)
      .def_readonly("distance", &NonrigidIcpResult::distance)
      .def_readonly("orientation", &NonrigidIcpResult::orientation)
      .def_readonly("iterations", &NonrigidIcpResult::iterations)
      .def_readonly("folded", &NonrigidIcpResult::folded);

  py::class_<NonrigidIcp>(m, "NonrigidIcp",
                          "Non-rigid ICP of one template topology; its operators built once.")
      .def(py::init<Eigen::Index, const TrianglesRef&>(), py::arg("num_vertices"),
           py::arg("triangles"), py::call_guard<py::gil_scoped_release>())
      .def(
          "fit",
          [](const NonrigidIcp& icp, const PointsRef& initial, const PointsRef& reference,
             const TriangleBvh& scan, const TrianglesRef& corners, const PointsRef& weights,
             const PointsRef& targets, const Mask& candidates, const NonrigidIcpOptions& options) {
            py::gil_scoped_release release;
            return icp.fit(
                initial, reference, scan,
                LandmarkConstraints{Eigen::MatrixXi(corners), Points(weights), Points(targets)},
                candidates, options);
          },
          py::arg("initial"), py::arg("reference"), py::arg("scan"), py::arg("landmark_corners"),
          py::arg("landmark_weights"), py::arg("landmark_targets"), py::arg("candidates"),
          py::arg("options"));
}

}  // namespace mimic::python
