// The Python module `_core`: a thin dispatch over the C++ core. Validation with Python-level
// messages happens in operators/; the core still checks everything and raises ValueError
// (InvalidInput) or RuntimeError (SolverError) on its own.
#include <pybind11/pybind11.h>

#include "bindings.h"

#ifndef MIMIC_VERSION
#define MIMIC_VERSION "0.0.0"
#endif

PYBIND11_MODULE(_core, m) {
  m.doc() = "Mimic's native core: registration, RBF warps, Loop subdivision, spatial search.";
  m.attr("__version__") = MIMIC_VERSION;
  m.attr("built_for_python") = PY_VERSION;
  mimic::python::adapt_to_numpy();
  mimic::python::bind_registration(m);
  mimic::python::bind_rbf(m);
  mimic::python::bind_subdivision(m);
  mimic::python::bind_spatial(m);
  mimic::python::bind_surface(m);
  mimic::python::bind_fitting(m);
  mimic::python::bind_expression(m);
}
