#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings.h"
#include "mimic/shape_model_fit.h"

namespace py = pybind11;

namespace mimic::python {

void bind_shape_model_fit(py::module_& m) {
  OptionsClass<ShapeModelFitOptions>(
      m, "ShapeModelFitOptions", "The morphable-model fit's settings; the defaults are the core's.")
      .field("iterations", &ShapeModelFitOptions::iterations, "Gauss-Newton steps at most")
      .field("landmark_weight", &ShapeModelFitOptions::landmark_weight,
             "per landmark coordinate, against one point-to-plane match")
      .field("tolerance", &ShapeModelFitOptions::tolerance,
             "stop when no fitted vertex moved more than this in a step")
      .field("trim_deviations", &ShapeModelFitOptions::trim_deviations,
             "matches this many robust deviations from the median are left out; 0 keeps all")
      .field("trim_floor", &ShapeModelFitOptions::trim_floor,
             "and only when they are also this far from it")
      .field("fit_scale", &ShapeModelFitOptions::fit_scale, "the pose may change the scale")
      .field("rejection", &ShapeModelFitOptions::rejection, "which matches to refuse")
      .done();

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
        const ShapeModel model(base, basis, column_scale, prior, lower, upper);
        const LandmarkConstraints landmarks{Eigen::MatrixXi(corners), Points(weights),
                                            Points(targets)};
        return ShapeModelFit(model, triangles, fitted, landmarks, options).fit(scan);
      },
      py::arg("base"), py::arg("basis"), py::arg("column_scale"), py::arg("prior"),
      py::arg("lower"), py::arg("upper"), py::arg("triangles"), py::arg("fitted"), py::arg("scan"),
      py::arg("landmark_corners"), py::arg("landmark_weights"), py::arg("landmark_targets"),
      py::arg("options"),
      "ShapeModelFit(ShapeModel(base, basis, column_scale, prior, lower, upper), triangles, "
      "fitted, landmarks, options).fit(scan)");
}

}  // namespace mimic::python
