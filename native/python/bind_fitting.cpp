#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings.h"
#include "mimic/nonrigid_icp.h"
#include "mimic/shape_model_fit.h"

namespace py = pybind11;

namespace mimic::python {

void bind_fitting(py::module_& m) {
  py::class_<NonrigidIcpOptions>(m, "NonrigidIcpOptions")
      .def(py::init<>())
      .def_readwrite("stiffness", &NonrigidIcpOptions::stiffness)
      .def_readwrite("iterations_per_stage", &NonrigidIcpOptions::iterations_per_stage)
      .def_readwrite("landmark_weight", &NonrigidIcpOptions::landmark_weight)
      .def_readwrite("point_to_plane", &NonrigidIcpOptions::point_to_plane)
      .def_readwrite("proximity", &NonrigidIcpOptions::proximity)
      .def_readwrite("rejection", &NonrigidIcpOptions::rejection)
      .def_readwrite("tension", &NonrigidIcpOptions::tension)
      .def_readwrite("tension_weights", &NonrigidIcpOptions::tension_weights)
      .def_readwrite("bending_weights", &NonrigidIcpOptions::bending_weights);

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
            return icp.fit(initial, reference, scan, LandmarkConstraints{Eigen::MatrixXi(corners), Points(weights), Points(targets)},
                           candidates, options);
          },
          py::arg("initial"), py::arg("reference"), py::arg("scan"), py::arg("landmark_corners"),
          py::arg("landmark_weights"), py::arg("landmark_targets"), py::arg("candidates"),
          py::arg("options"));

  py::class_<ShapeModelFitOptions>(m, "ShapeModelFitOptions")
      .def(py::init<>())
      .def_readwrite("iterations", &ShapeModelFitOptions::iterations)
      .def_readwrite("landmark_weight", &ShapeModelFitOptions::landmark_weight)
      .def_readwrite("tolerance", &ShapeModelFitOptions::tolerance)
      .def_readwrite("trim_deviations", &ShapeModelFitOptions::trim_deviations)
      .def_readwrite("trim_floor", &ShapeModelFitOptions::trim_floor)
      .def_readwrite("fit_scale", &ShapeModelFitOptions::fit_scale)
      .def_readwrite("rejection", &ShapeModelFitOptions::rejection);

  py::class_<ShapeModelIteration>(m, "ShapeModelIteration")
      .def_readonly("matched", &ShapeModelIteration::matched)
      .def_readonly("rms_plane", &ShapeModelIteration::rms_plane)
      .def_readonly("landmark_rms", &ShapeModelIteration::landmark_rms)
      .def_readonly("step", &ShapeModelIteration::step);

  py::class_<ShapeModelFitResult>(m, "ShapeModelFitResult")
      .def_readonly("vertices", &ShapeModelFitResult::vertices)
      .def_readonly("coefficients", &ShapeModelFitResult::coefficients)
      .def_readonly("rotation", &ShapeModelFitResult::rotation)
      .def_readonly("translation", &ShapeModelFitResult::translation)
      .def_readonly("scale", &ShapeModelFitResult::scale)
      .def_readonly("centre", &ShapeModelFitResult::centre)
      .def_readonly("orientation", &ShapeModelFitResult::orientation)
      .def_readonly("iterations", &ShapeModelFitResult::iterations);

  m.def(
      "fit_shape_model",
      [](const PointsRef& base, const ShapeBasisRef& basis, const Eigen::VectorXd& column_scale,
         const Eigen::VectorXd& prior, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
         const TrianglesRef& triangles, const Mask& fitted, const TriangleBvh& scan,
         const TrianglesRef& corners, const PointsRef& weights, const PointsRef& targets,
         const ShapeModelFitOptions& options) {
        py::gil_scoped_release release;
        return fit_shape_model(base, basis, column_scale, prior, lower, upper, triangles, fitted,
                               scan, LandmarkConstraints{Eigen::MatrixXi(corners), Points(weights), Points(targets)}, options);
      },
      py::arg("base"), py::arg("basis"), py::arg("column_scale"), py::arg("prior"),
      py::arg("lower"), py::arg("upper"), py::arg("triangles"), py::arg("fitted"),
      py::arg("scan"), py::arg("landmark_corners"), py::arg("landmark_weights"),
      py::arg("landmark_targets"), py::arg("options"));
  m.def("bounded_least_squares", &bounded_least_squares, py::arg("h"), py::arg("g"),
        py::arg("lower"), py::arg("upper"));
}

}  // namespace mimic::python
