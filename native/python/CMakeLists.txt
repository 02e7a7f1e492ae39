# The thin binding: one bind_<topic>.cpp per header group, dispatched from module.cpp.
pybind11_add_module(_core MODULE
  module.cpp
  numpy_compat.cpp
  bind_registration.cpp
  bind_rbf.cpp
  bind_subdivision.cpp
  bind_spatial.cpp
  bind_surface.cpp
  bind_fitting.cpp
  bind_expression.cpp
  bind_motion_analysis.cpp
)
target_link_libraries(_core PRIVATE mimic_core)
target_compile_options(_core PRIVATE -Wall -Wextra)
# The module lands inside the assembled add-on package.
set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${MIMIC_ADDON_DIR})
target_compile_definitions(_core PRIVATE MIMIC_VERSION="${PROJECT_VERSION}")
