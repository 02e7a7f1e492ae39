#pragma once
#include <pybind11/pybind11.h>

#include "index_arrays.h"

namespace mimic::python {

void bind_registration(pybind11::module_& m);
void bind_rbf(pybind11::module_& m);
void bind_subdivision(pybind11::module_& m);
void bind_spatial(pybind11::module_& m);
void bind_surface(pybind11::module_& m);
void bind_fitting(pybind11::module_& m);
void bind_expression(pybind11::module_& m);
void bind_motion_analysis(pybind11::module_& m);

// Makes Debian 12's pybind11 work with NumPy 2 as well as 1.x (numpy_compat.cpp).
void adapt_to_numpy();

}  // namespace mimic::python
