#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <tuple>

#include "bindings.h"
#include "mimic/kdtree.h"

namespace py = pybind11;

namespace mimic::python {

void bind_kdtree(py::module_& m) {
  py::class_<KdTree>(m, "KdTree", "k-d tree over (P,3) points, built once.")
      .def(py::init<const PointsRef&, int>(), py::arg("points"), py::arg("leaf_size") = 12,
           py::call_guard<py::gil_scoped_release>())
      .def_property_readonly("size", &KdTree::size)
      .def(
          "nearest",
          [](const KdTree& t, const PointsRef& q) {
            Eigen::VectorXi idx;
            Eigen::VectorXd dist;
            {
              py::gil_scoped_release release;
              t.nearest(q, idx, dist);
            }
            return std::make_tuple(idx, dist);
          },
          py::arg("queries"), "-> (indices (Q,), distances (Q,))")
      .def(
          "knn",
          [](const KdTree& t, const PointsRef& q, int k) {
            Eigen::MatrixXi idx;
            Eigen::MatrixXd dist;
            {
              py::gil_scoped_release release;
              t.knn(q, k, idx, dist);
            }
            return std::make_tuple(idx, dist);
          },
          py::arg("queries"), py::arg("k"), "-> (indices (Q,k), distances (Q,k)), nearest first")
      .def(
          "radius",
          [](const KdTree& t, const Eigen::Vector3d& q, double r) {
            const auto found = t.radius(q, r);
            Eigen::VectorXi idx(static_cast<Eigen::Index>(found.size()));
            Eigen::VectorXd dist(static_cast<Eigen::Index>(found.size()));
            for (size_t i = 0; i < found.size(); ++i) {
              idx[static_cast<Eigen::Index>(i)] = found[i].first;
              dist[static_cast<Eigen::Index>(i)] = found[i].second;
            }
            return std::make_tuple(idx, dist);
          },
          py::arg("query"), py::arg("radius"),
          "-> (indices, distances) within radius, nearest first");
}

}  // namespace mimic::python
