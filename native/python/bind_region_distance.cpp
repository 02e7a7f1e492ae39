#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "mimic/region_distance.h"

namespace py = pybind11;

namespace mimic::python {

void bind_region_distance(py::module_& m) {
  m.def("distance_from_region", &distance_from_region, py::arg("topology"), py::arg("vertices"),
        py::arg("region"), py::arg("limit"), py::call_guard<py::gil_scoped_release>());
}

}  // namespace mimic::python
