#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "mimic/normals.h"

namespace py = pybind11;

namespace mimic::python {

void bind_normals(py::module_& m) {
  m.def("face_normals", &face_normals, py::arg("vertices"), py::arg("triangles"));
  m.def("vertex_normals", &vertex_normals, py::arg("vertices"), py::arg("triangles"));
}

}  // namespace mimic::python
