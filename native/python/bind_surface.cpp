#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <limits>

#include "bindings.h"
#include "mimic/mesh_topology.h"
#include "mimic/projection.h"
#include "mimic/smoothing.h"
#include "mimic/triangle_bvh.h"

namespace py = pybind11;

namespace mimic::python {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

void bind_surface(py::module_& m) {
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

  m.def("face_normals", &face_normals, py::arg("vertices"), py::arg("triangles"));
  m.def("vertex_normals", &vertex_normals, py::arg("vertices"), py::arg("triangles"));
  m.def("closest_point_lanes", &closest_point_lanes,
        "Triangles a closest-point search measures at once here: 8 with AVX2, else 4 (or with "
        "MIMIC_NO_AVX2 set).");
  m.def("count_flipped_triangles", &count_flipped_triangles, py::arg("reference"),
        py::arg("deformed"), py::arg("triangles"));
  m.def("distance_from_region", &distance_from_region, py::arg("topology"), py::arg("vertices"),
        py::arg("region"), py::arg("limit"), py::call_guard<py::gil_scoped_release>());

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

  m.def("cylindrical_projection", &cylindrical_projection, py::arg("scan"), py::arg("vertices"),
        py::arg("axis_point"), py::arg("axis_direction"), py::arg("max_distance") = kInf,
        py::call_guard<py::gil_scoped_release>());
  m.def("normal_projection", &normal_projection, py::arg("scan"), py::arg("vertices"),
        py::arg("normals"), py::arg("max_distance") = kInf,
        py::call_guard<py::gil_scoped_release>());

  py::class_<RejectionOptions>(m, "RejectionOptions")
      .def(py::init([](double max_distance, double max_normal_angle_deg, bool reject_boundary) {
             return RejectionOptions{max_distance, max_normal_angle_deg, reject_boundary};
           }),
           py::arg("max_distance") = kInf, py::arg("max_normal_angle_deg") = 180.0,
           py::arg("reject_boundary") = true)
      .def_readwrite("max_distance", &RejectionOptions::max_distance)
      .def_readwrite("max_normal_angle_deg", &RejectionOptions::max_normal_angle_deg)
      .def_readwrite("reject_boundary", &RejectionOptions::reject_boundary);
  py::class_<MatchRejection>(m, "MatchRejection")
      .def_readonly("accepted", &MatchRejection::accepted)
      .def_readonly("missing", &MatchRejection::missing)
      .def_readonly("too_far", &MatchRejection::too_far)
      .def_readonly("normals_disagree", &MatchRejection::normals_disagree)
      .def_readonly("on_boundary", &MatchRejection::on_boundary);
  m.def("scan_orientation", &scan_orientation, py::arg("hits"), py::arg("vertex_normals"),
        py::arg("max_distance"));
  m.def("reject_matches", &reject_matches, py::arg("hits"), py::arg("vertex_normals"),
        py::arg("orientation"), py::arg("options"), py::arg("candidates") = Mask());

  py::class_<SnapResult>(m, "SnapResult")
      .def_readonly("vertices", &SnapResult::vertices)
      .def_readonly("matched", &SnapResult::matched)
      .def_readonly("rejection", &SnapResult::rejection);
  m.def("snap_to_surface", &snap_to_surface, py::arg("vertices"), py::arg("topology"),
        py::arg("scan"), py::arg("orientation"), py::arg("rejection"),
        py::arg("candidates") = Mask(), py::arg("diffusion_passes") = 30,
        py::call_guard<py::gil_scoped_release>());
  py::class_<UnfoldResult>(m, "UnfoldResult")
      .def_readonly("vertices", &UnfoldResult::vertices)
      .def_readonly("moved", &UnfoldResult::moved)
      .def_readonly("folded_before", &UnfoldResult::folded_before)
      .def_readonly("folded_after", &UnfoldResult::folded_after);
  m.def("unfold", &unfold, py::arg("vertices"), py::arg("reference"), py::arg("topology"),
        py::arg("max_rounds") = 4, py::call_guard<py::gil_scoped_release>());
  m.def("keep_unfolded_at_folds", &keep_unfolded_at_folds, py::arg("before"), py::arg("after"),
        py::arg("reference"), py::arg("topology"), py::arg("rings") = 2, py::arg("rounds") = 4,
        py::call_guard<py::gil_scoped_release>());

  m.def("laplacian_smooth", &laplacian_smooth, py::arg("vertices"), py::arg("topology"),
        py::arg("factor"), py::arg("iterations"), py::arg("mask") = Mask(),
        py::call_guard<py::gil_scoped_release>());
  m.def("taubin_smooth", &taubin_smooth, py::arg("vertices"), py::arg("topology"), py::arg("lam"),
        py::arg("mu"), py::arg("iterations"), py::arg("mask") = Mask(),
        py::call_guard<py::gil_scoped_release>());
  py::class_<HarmonicExtension>(m, "HarmonicExtension",
                                "Harmonic interpolation over a band of vertices, factorised once.")
      .def(py::init<const MeshTopology&, const Mask&>(), py::arg("topology"), py::arg("band"),
           py::call_guard<py::gil_scoped_release>())
      .def("apply", &HarmonicExtension::apply, py::arg("values"),
           py::call_guard<py::gil_scoped_release>())
      .def_property_readonly("band", &HarmonicExtension::band);
  m.def("border_ring", &border_ring, py::arg("topology"), py::arg("region"), py::arg("width") = 1);
  m.def("border_smooth", &border_smooth, py::arg("vertices"), py::arg("topology"),
        py::arg("region"), py::arg("passes") = 2, py::arg("width") = 1,
        py::call_guard<py::gil_scoped_release>());
}

}  // namespace mimic::python
