#pragma once
// One bind_<header>.cpp per header of the core, each defining bind_<header>; module.cpp calls
// them in this order, which registers every type before a signature or default uses it.
#include <pybind11/pybind11.h>

#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "index_arrays.h"

namespace mimic::python {

void bind_procrustes(pybind11::module_& m);
void bind_rbf_warp(pybind11::module_& m);
void bind_loop_subdivision(pybind11::module_& m);
void bind_kdtree(pybind11::module_& m);
void bind_mesh_topology(pybind11::module_& m);
void bind_normals(pybind11::module_& m);
void bind_region_distance(pybind11::module_& m);
void bind_triangle_bvh(pybind11::module_& m);
void bind_projection(pybind11::module_& m);
void bind_match_rejection(pybind11::module_& m);
void bind_snap_to_surface(pybind11::module_& m);
void bind_smoothing(pybind11::module_& m);
void bind_harmonic_extension(pybind11::module_& m);
void bind_fold_repair(pybind11::module_& m);
void bind_nonrigid_icp(pybind11::module_& m);
void bind_bounded_least_squares(pybind11::module_& m);
void bind_shape_model_fit(pybind11::module_& m);
void bind_motion_vectors(pybind11::module_& m);
void bind_clone_thesis(pybind11::module_& m);
void bind_deformation_transfer(pybind11::module_& m);
void bind_motion_analysis(pybind11::module_& m);

// Makes Debian 12's pybind11 work with NumPy 2 as well as 1.x (numpy_compat.cpp).
void adapt_to_numpy();

/// An option struct of the core as a Python class whose defaults are the struct's own: made with
/// keywords (`NonrigidIcpOptions(landmark_weight=0.5)`), read and written field by field, shown
/// by repr(), compared with ==, and listed by `fields` (its names, in order) and `as_dict()`.
/// Python never restates a default. An unknown keyword is a TypeError that names the fields.
template <typename T>
class OptionsClass {
 public:
  OptionsClass(pybind11::module_& m, const char* name, const char* doc)
      : cls_(m, name, doc), name_(name) {}

  template <typename Field>
  OptionsClass& field(const char* name, Field T::*member, const char* doc) {
    cls_.def_readwrite(name, member, doc);
    fields_.emplace_back(name);
    return *this;
  }

  /// Adds the constructor and the dunder methods once every field is declared.
  pybind11::class_<T> done() {
    namespace py = pybind11;
    const std::vector<std::string> fields = fields_;
    const std::string name = name_;
    py::tuple names(fields.size());
    for (size_t i = 0; i < fields.size(); ++i) names[i] = py::str(fields[i]);
    cls_.attr("fields") = names;
    cls_.def(py::init([fields, name](const py::kwargs& kwargs) {
      py::object options = py::cast(T());
      for (const auto& item : kwargs) {
        const std::string key = py::str(item.first);
        if (std::find(fields.begin(), fields.end(), key) == fields.end()) {
          std::string known;
          for (const auto& f : fields) known += (known.empty() ? "" : ", ") + f;
          throw py::type_error(name + " has no option '" + key + "'; its options: " + known);
        }
        py::setattr(options, key.c_str(), item.second);
      }
      return options.cast<T>();
    }));
    cls_.def("as_dict", [fields](const py::object& self) {
      py::dict d;
      for (const auto& f : fields) {
        py::object v = self.attr(f.c_str());
        d[f.c_str()] = py::hasattr(v, "as_dict") ? v.attr("as_dict")() : v;
      }
      return d;
    });
    cls_.def("__repr__", [fields, name](const py::object& self) {
      std::string out = name + "(";
      for (size_t i = 0; i < fields.size(); ++i) {
        out +=
            (i ? ", " : "") + fields[i] + "=" + std::string(py::repr(self.attr(fields[i].c_str())));
      }
      return out + ")";
    });
    cls_.def("__eq__", [fields](const py::object& a, const py::object& b) {
      if (!py::type::of(a).is(py::type::of(b))) return false;
      const py::object array_equal = py::module_::import("numpy").attr("array_equal");
      for (const auto& f : fields) {
        const py::object x = a.attr(f.c_str()), y = b.attr(f.c_str());
        const bool same = py::hasattr(x, "shape") ? array_equal(x, y).cast<bool>() : x.equal(y);
        if (!same) return false;
      }
      return true;
    });
    return cls_;
  }

 private:
  pybind11::class_<T> cls_;
  std::string name_;
  std::vector<std::string> fields_;
};

}  // namespace mimic::python
