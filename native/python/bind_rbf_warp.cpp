#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings.h"
#include "mimic/rbf_warp.h"

namespace py = pybind11;

namespace mimic::python {

void bind_rbf_warp(py::module_& m) {
  py::class_<RbfWarp>(m, "RbfWarp",
                      "RBF warp fitted once to displacements at centres, applied to any points.")
      .def(py::init([](const PointsRef& centres, const PointsRef& displacements,
                       const std::string& kernel, double length_scale, double regularization,
                       bool affine) {
             RbfOptions o;
             o.kernel = rbf_kernel_from_name(kernel);
             o.length_scale = length_scale;
             o.regularization = regularization;
             o.affine = affine;
             return RbfWarp(centres, displacements, o);
           }),
           py::arg("centres"), py::arg("displacements"), py::arg("kernel") = "thesis",
           py::arg("length_scale") = 1.0, py::arg("regularization") = 0.0, py::arg("affine") = true)
      .def("displacement", &RbfWarp::displacement, py::arg("points"),
           py::call_guard<py::gil_scoped_release>(), "F(x) for (P,3) points")
      .def("apply", &RbfWarp::apply, py::arg("points"), py::call_guard<py::gil_scoped_release>(),
           "x + F(x) for (P,3) points")
      .def_property_readonly("centres", &RbfWarp::centres)
      .def_property_readonly("weights", &RbfWarp::weights)
      .def_property_readonly("affine", &RbfWarp::affine)
      .def_property_readonly("rcond", &RbfWarp::rcond)
      .def("leave_one_out_errors", &RbfWarp::leave_one_out_errors,
           "(N,3): each centre's displacement minus the warp of the others' prediction")
      .def_property_readonly("kernel",
                             [](const RbfWarp& w) { return rbf_kernel_name(w.options().kernel); })
      .def_property_readonly("length_scale",
                             [](const RbfWarp& w) { return w.options().length_scale; })
      .def_property_readonly("regularization",
                             [](const RbfWarp& w) { return w.options().regularization; })
      .def_property_readonly("affine", [](const RbfWarp& w) { return w.options().affine; });
  m.def("rbf_kernel_names", &rbf_kernel_names);
  m.def(
      "rbf_kernel_value",
      [](const std::string& kernel, double r, double length_scale) {
        return rbf_kernel_value(rbf_kernel_from_name(kernel), r, length_scale);
      },
      py::arg("kernel"), py::arg("r"), py::arg("length_scale") = 1.0);
}

}  // namespace mimic::python
