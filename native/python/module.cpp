// The Python module `_core`: a thin dispatch over the C++ core. Validation with Python-level
// messages happens in operators/; the core still checks everything and raises its own
// `_core.InvalidInput` (a ValueError) or `_core.SolverError` (a RuntimeError), so that a caller
// can tell the core's refusal from a ValueError of NumPy's.
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "mimic/errors.h"

#ifndef MIMIC_VERSION
#define MIMIC_VERSION "0.0.0"
#endif

PYBIND11_MODULE(_core, m) {
  m.doc() = "Mimic's native core: registration, RBF warps, Loop subdivision, spatial search.";
  m.attr("__version__") = MIMIC_VERSION;
  m.attr("built_for_python") = PY_VERSION;
  mimic::python::adapt_to_numpy();
  pybind11::register_exception<mimic::InvalidInput>(m, "InvalidInput", PyExc_ValueError);
  pybind11::register_exception<mimic::SolverError>(m, "SolverError", PyExc_RuntimeError);
  mimic::python::bind_procrustes(m);
  mimic::python::bind_rbf_warp(m);
  mimic::python::bind_loop_subdivision(m);
  mimic::python::bind_kdtree(m);
  mimic::python::bind_mesh_topology(m);
  mimic::python::bind_normals(m);
  mimic::python::bind_region_distance(m);
  mimic::python::bind_triangle_bvh(m);
  mimic::python::bind_projection(m);
  mimic::python::bind_match_rejection(m);
  mimic::python::bind_snap_to_surface(m);
  mimic::python::bind_smoothing(m);
  mimic::python::bind_harmonic_extension(m);
  mimic::python::bind_fold_repair(m);
  mimic::python::bind_nonrigid_icp(m);
  mimic::python::bind_bounded_least_squares(m);
  mimic::python::bind_shape_model_fit(m);
  mimic::python::bind_motion_vectors(m);
  mimic::python::bind_clone_thesis(m);
  mimic::python::bind_deformation_transfer(m);
  mimic::python::bind_motion_analysis(m);
}
