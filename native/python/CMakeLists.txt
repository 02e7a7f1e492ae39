# The thin binding: one bind_<header>.cpp per header of the core, dispatched from module.cpp.
pybind11_add_module(_core MODULE
  module.cpp
  numpy_compat.cpp
  bind_procrustes.cpp
  bind_rbf_warp.cpp
  bind_loop_subdivision.cpp
  bind_kdtree.cpp
  bind_mesh_topology.cpp
  bind_normals.cpp
  bind_region_distance.cpp
  bind_triangle_bvh.cpp
  bind_projection.cpp
  bind_match_rejection.cpp
  bind_snap_to_surface.cpp
  bind_smoothing.cpp
  bind_harmonic_extension.cpp
  bind_fold_repair.cpp
  bind_nonrigid_icp.cpp
  bind_bounded_least_squares.cpp
  bind_shape_model_fit.cpp
  bind_motion_vectors.cpp
  bind_clone_thesis.cpp
  bind_deformation_transfer.cpp
  bind_motion_analysis.cpp
)
target_link_libraries(_core PRIVATE mimic_core)
target_compile_options(_core PRIVATE -Wall -Wextra)
# The module lands inside the assembled add-on package.
set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${MIMIC_ADDON_DIR})
target_compile_definitions(_core PRIVATE MIMIC_VERSION="${PROJECT_VERSION}")
