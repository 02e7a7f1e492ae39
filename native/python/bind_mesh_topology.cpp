#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "mimic/mesh_topology.h"

namespace py = pybind11;

namespace mimic::python {

void bind_mesh_topology(py::module_& m) {
  py::class_<MeshTopology>(m, "MeshTopology", "Connectivity of a triangle mesh, built once.")
      .def(py::init<Eigen::Index, const TrianglesRef&>(), py::arg("num_vertices"),
           py::arg("triangles"), py::call_guard<py::gil_scoped_release>())
      .def_property_readonly("num_vertices", &MeshTopology::num_vertices)
      .def_property_readonly("boundary_vertices",
                             [](const MeshTopology& t) {
                               const auto& b = t.boundary_vertices();
                               Mask out(static_cast<Eigen::Index>(b.size()));
                               for (size_t i = 0; i < b.size(); ++i)
                                 out[static_cast<Eigen::Index>(i)] = b[i];
                               return out;
                             })
      .def("graph_laplacian", &MeshTopology::graph_laplacian);
}

}  // namespace mimic::python
