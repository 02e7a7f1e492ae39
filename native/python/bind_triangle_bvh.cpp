#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include <limits>

#include "bindings.h"
#include "mimic/triangle_bvh.h"

namespace py = pybind11;

namespace mimic::python {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

void bind_triangle_bvh(py::module_& m) {
  py::class_<SurfaceHits>(m, "SurfaceHits", "Where queries met a surface; triangle -1: nothing.")
      .def_readonly("points", &SurfaceHits::points)
      .def_readonly("triangle", &SurfaceHits::triangle)
      .def_readonly("barycentric", &SurfaceHits::barycentric)
      .def_readonly("distance", &SurfaceHits::distance)
      .def_readonly("normals", &SurfaceHits::normals)
      .def_readonly("on_boundary", &SurfaceHits::on_boundary);

  py::class_<TriangleBvh>(m, "TriangleBvh", "Embree BVH over a triangle mesh, built once.")
      .def(py::init<const PointsRef&, const TrianglesRef&>(), py::arg("vertices"),
           py::arg("triangles"), py::call_guard<py::gil_scoped_release>())
      .def("ray_cast", &TriangleBvh::ray_cast, py::arg("origins"), py::arg("directions"),
           py::arg("both_directions") = false, py::arg("max_distance") = kInf,
           py::call_guard<py::gil_scoped_release>())
      .def("closest_points",
           py::overload_cast<const PointsRef&, double, const Eigen::VectorXd&>(
               &TriangleBvh::closest_points, py::const_),
           py::arg("queries"), py::arg("max_distance") = kInf,
           py::arg("radius_hints") = Eigen::VectorXd(), py::call_guard<py::gil_scoped_release>())
      .def("prepare", &TriangleBvh::prepare, py::arg("closest_points") = true,
           py::arg("rays") = false, py::call_guard<py::gil_scoped_release>(),
           "Build the search structures now rather than on first use.")
      .def_property_readonly("vertex_normals", &TriangleBvh::vertex_normals)
      .def_property_readonly("num_vertices",
                             [](const TriangleBvh& b) { return b.vertices().rows(); })
      .def_property_readonly("boundary_vertices", [](const TriangleBvh& b) {
        const auto& f = b.boundary_vertices();
        Mask out(static_cast<Eigen::Index>(f.size()));
        for (size_t i = 0; i < f.size(); ++i) out[static_cast<Eigen::Index>(i)] = f[i];
        return out;
      });
  m.def("closest_point_lanes", &closest_point_lanes,
        "Triangles a closest-point search measures at once here: 8 with AVX2, else 4 (or with "
        "MIMIC_NO_AVX2 set).");
}

}  // namespace mimic::python
