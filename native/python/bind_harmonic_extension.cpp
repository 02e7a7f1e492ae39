#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "mimic/harmonic_extension.h"

namespace py = pybind11;

namespace mimic::python {

void bind_harmonic_extension(py::module_& m) {
  py::class_<HarmonicExtension>(m, "HarmonicExtension",
                                "Harmonic interpolation over a band of vertices, factorised once.")
      .def(py::init<const MeshTopology&, const Mask&>(), py::arg("topology"), py::arg("band"),
           py::call_guard<py::gil_scoped_release>())
      .def("apply", &HarmonicExtension::apply, py::arg("values"),
           py::call_guard<py::gil_scoped_release>())
      .def_property_readonly("band", &HarmonicExtension::band);
}

}  // namespace mimic::python
