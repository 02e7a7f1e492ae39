#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <optional>

#include "bindings.h"
#include "mimic/procrustes.h"

namespace py = pybind11;

namespace mimic::python {

void bind_procrustes(py::module_& m) {
  py::class_<SimilarityTransform>(m, "SimilarityTransform",
                                  "x -> scale * rotation @ x + translation")
      .def(py::init([](double scale, const Eigen::Matrix3d& rotation,
                       const Eigen::Vector3d& translation) {
             return SimilarityTransform{scale, rotation, translation};
           }),
           py::arg("scale") = 1.0, py::arg("rotation") = Eigen::Matrix3d::Identity(),
           py::arg("translation") = Eigen::Vector3d::Zero())
      .def_readonly("scale", &SimilarityTransform::scale)
      .def_readonly("rotation", &SimilarityTransform::rotation)
      .def_readonly("translation", &SimilarityTransform::translation)
      .def("matrix", &SimilarityTransform::matrix, "The 4x4 homogeneous matrix.")
      .def("apply", &SimilarityTransform::apply, py::arg("points"), "(P,3) -> (P,3)")
      .def("inverse", &SimilarityTransform::inverse);

  py::class_<ProcrustesResult>(m, "ProcrustesResult")
      .def_readonly("transform", &ProcrustesResult::transform)
      .def_readonly("residuals", &ProcrustesResult::residuals)
      .def_readonly("rms", &ProcrustesResult::rms)
      .def_readonly("reflected", &ProcrustesResult::reflected);

  py::class_<RobustProcrustesResult, ProcrustesResult>(m, "RobustProcrustesResult")
      .def_readonly("weights", &RobustProcrustesResult::weights)
      .def_readonly("outliers", &RobustProcrustesResult::outliers)
      .def_readonly("robust_sigma", &RobustProcrustesResult::robust_sigma)
      .def_readonly("iterations", &RobustProcrustesResult::iterations);

  m.def(
      "procrustes",
      [](const PointsRef& source, const PointsRef& target, std::optional<Eigen::VectorXd> weights,
         bool allow_scale, bool allow_reflection) {
        return procrustes(source, target, weights.value_or(Eigen::VectorXd()),
                          {allow_scale, allow_reflection});
      },
      py::arg("source"), py::arg("target"), py::arg("weights") = py::none(),
      py::arg("allow_scale") = true, py::arg("allow_reflection") = false,
      "Similarity (Umeyama) mapping source (P,3) onto target (P,3).");

  m.def(
      "robust_procrustes",
      [](const PointsRef& source, const PointsRef& target, std::optional<Eigen::VectorXd> weights,
         bool allow_scale, bool allow_reflection, double tukey_c, double outlier_sigmas,
         double min_outlier_distance, double min_scale, int max_iterations) {
        RobustProcrustesOptions o;
        o.fit = {allow_scale, allow_reflection};
        o.tukey_c = tukey_c;
        o.outlier_sigmas = outlier_sigmas;
        o.min_outlier_distance = min_outlier_distance;
        o.min_scale = min_scale;
        o.max_iterations = max_iterations;
        return robust_procrustes(source, target, weights.value_or(Eigen::VectorXd()), o);
      },
      py::arg("source"), py::arg("target"), py::arg("weights") = py::none(),
      py::arg("allow_scale") = true, py::arg("allow_reflection") = false,
      py::arg("tukey_c") = 4.685, py::arg("outlier_sigmas") = 4.0,
      py::arg("min_outlier_distance") = 0.0, py::arg("min_scale") = 1e-9,
      py::arg("max_iterations") = 30,
      "Iteratively reweighted Procrustes (Tukey biweight) that names outlying pairs.");
}

}  // namespace mimic::python
