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
  mimic::python::bind_registration(m);
  mimic::python::bind_rbf(m);
  mimic::python::bind_subdivision(m);
  mimic::python::bind_spatial(m);
  mimic::python::bind_surface(m);
  mimic::python::bind_fitting(m);
  mimic::python::bind_expression(m);
  mimic::python::bind_motion_analysis(m);
}
